#include "agents/dataset.hpp"

#include <hdf5.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <numeric>

namespace sb::agents {

namespace fs = std::filesystem;

namespace {

constexpr int kSchemaVersion = 1;

// Owns an HDF5 identifier and closes it with the right function.
struct Handle {
  hid_t id = -1;
  herr_t (*closer)(hid_t) = nullptr;
  Handle(hid_t i, herr_t (*c)(hid_t)) : id(i), closer(c) {}
  ~Handle() {
    if (id >= 0 && closer) closer(id);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  operator hid_t() const { return id; }
};

void quiet_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

void write_string_attr(hid_t loc, const char* name, const std::string& value) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, std::max<std::size_t>(1, value.size()));
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(attr, type, value.empty() ? "" : value.c_str());
}

void write_int_attr(hid_t loc, const char* name, long long value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(loc, name, H5T_NATIVE_LLONG, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(attr, H5T_NATIVE_LLONG, &value);
}

std::string read_string_attr(hid_t loc, const char* name, const fs::path& file) {
  if (H5Aexists(loc, name) <= 0) throw DatasetError("dataset '" + file.string() + "': missing attribute '" + name + "'");
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attr), H5Tclose);
  if (H5Tget_class(type) != H5T_STRING) throw DatasetError("dataset '" + file.string() + "': attribute '" + name + "' is not a string");
  const std::size_t n = H5Tget_size(type);
  std::string out(n, '\0');
  Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem, n);
  if (H5Aread(attr, mem, out.data()) < 0) throw DatasetError("dataset '" + file.string() + "': unreadable attribute '" + name + "'");
  while (!out.empty() && out.back() == '\0') out.pop_back();
  return out;
}

long long read_int_attr(hid_t loc, const char* name, const fs::path& file) {
  if (H5Aexists(loc, name) <= 0) throw DatasetError("dataset '" + file.string() + "': missing attribute '" + name + "'");
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose);
  long long v = 0;
  if (H5Aread(attr, H5T_NATIVE_LLONG, &v) < 0) throw DatasetError("dataset '" + file.string() + "': unreadable attribute '" + name + "'");
  return v;
}

struct Field {
  const char* name;
  std::vector<hsize_t> dims;
  hid_t mem_type;
  bool compress;
};

std::vector<Field> fields(int episodes, int steps, int image_size, int proprio) {
  const hsize_t E = episodes, T = steps + 1, S = image_size;
  return {{"images", {E, T, S, S, 3}, H5T_NATIVE_UINT8, true},
          {"motor_actions", {E, T, static_cast<hsize_t>(sim::kMotorDims)}, H5T_NATIVE_FLOAT, false},
          {"sensor_actions", {E, T, static_cast<hsize_t>(sim::kSensorDims)}, H5T_NATIVE_FLOAT, false},
          {"rewards", {E, T}, H5T_NATIVE_FLOAT, false},
          {"proprio", {E, T, static_cast<hsize_t>(proprio)}, H5T_NATIVE_FLOAT, false},
          {"camera", {E, T, 3}, H5T_NATIVE_FLOAT, false},
          {"returns", {E}, H5T_NATIVE_FLOAT, false}};
}

// Writes one episode's slab [e, ...] of a dataset.
void write_slab(hid_t dset, const std::vector<hsize_t>& dims, hsize_t e, hid_t mem_type, const void* data) {
  Handle fspace(H5Dget_space(dset), H5Sclose);
  std::vector<hsize_t> start(dims.size(), 0), count = dims;
  start[0] = e;
  count[0] = 1;
  H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  Handle mspace(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose);
  if (H5Dwrite(dset, mem_type, mspace, fspace, H5P_DEFAULT, data) < 0) throw DatasetError("HDF5 write failed");
}

}  // namespace

double Episode::episode_return() const { return std::accumulate(rewards.begin(), rewards.end(), 0.0); }

std::string file_fnv1a64(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DatasetError("cannot read '" + file.string() + "'");
  std::uint64_t h = 0xcbf29ce484222325ull;
  char buf[1 << 16];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    for (std::streamsize i = 0; i < in.gcount(); ++i) h = (h ^ static_cast<unsigned char>(buf[i])) * 0x100000001b3ull;
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

struct DatasetWriter::Impl {
  fs::path file, tmp;
  hid_t fid = -1;
  std::vector<Field> fields;
  std::vector<hid_t> dsets;
  int steps = 0, image_size = 0, proprio = 0, written = 0, episodes = 0;
  ~Impl() {
    for (hid_t d : dsets) H5Dclose(d);
    if (fid >= 0) {
      H5Fclose(fid);
      fs::remove(tmp);  // not closed properly: never leave a half-written file behind
    }
  }
};

DatasetWriter::DatasetWriter(const fs::path& file, const DatasetInfo& info, int episodes, int steps, int image_size, int proprio_size)
    : impl_(std::make_unique<Impl>()) {
  quiet_hdf5();
  Impl& im = *impl_;
  im.file = file;
  im.tmp = file.string() + ".tmp";
  im.steps = steps;
  im.image_size = image_size;
  im.proprio = proprio_size;
  im.episodes = episodes;
  im.fid = H5Fcreate(im.tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (im.fid < 0) throw DatasetError("cannot create '" + file.string() + "'");
  write_int_attr(im.fid, "schema_version", kSchemaVersion);
  write_string_attr(im.fid, "env", info.env);
  write_string_attr(im.fid, "view", info.view);
  write_string_attr(im.fid, "policy", info.policy);
  write_string_attr(im.fid, "commit", info.commit);
  write_string_attr(im.fid, "expert_weights_fnv1a64", info.expert_hash);
  write_int_attr(im.fid, "action_repeat", info.action_repeat);
  write_int_attr(im.fid, "time_limit", info.time_limit);
  write_int_attr(im.fid, "seed", static_cast<long long>(info.seed));
  im.fields = fields(episodes, steps, image_size, proprio_size);
  for (const Field& f : im.fields) {
    Handle space(H5Screate_simple(static_cast<int>(f.dims.size()), f.dims.data(), nullptr), H5Sclose);
    Handle plist(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    std::vector<hsize_t> chunk = f.dims;
    chunk[0] = 1;
    H5Pset_chunk(plist, static_cast<int>(chunk.size()), chunk.data());
    H5Pset_obj_track_times(plist, 0);  // no timestamps: the same episodes give the same bytes
    if (f.compress) H5Pset_deflate(plist, 1);
    const hid_t file_type = f.mem_type == H5T_NATIVE_UINT8 ? H5T_STD_U8LE : H5T_IEEE_F32LE;
    const hid_t d = H5Dcreate2(im.fid, f.name, file_type, space, H5P_DEFAULT, plist, H5P_DEFAULT);
    if (d < 0) throw DatasetError("cannot create dataset '" + std::string(f.name) + "' in '" + file.string() + "'");
    im.dsets.push_back(d);
  }
}

DatasetWriter::~DatasetWriter() = default;

void DatasetWriter::add(const Episode& ep) {
  Impl& im = *impl_;
  const std::size_t T = im.steps + 1;
  if (ep.actions.size() != T || ep.rewards.size() != T || ep.proprio.size() != T || ep.camera.size() != T || ep.images.size() != T)
    throw DatasetError("episode has the wrong length for '" + im.file.string() + "'");
  if (im.written >= im.episodes) throw DatasetError("too many episodes for '" + im.file.string() + "'");
  const std::size_t S = im.image_size;
  std::vector<std::uint8_t> images(T * S * S * 3);
  for (std::size_t t = 0; t < T; ++t) {
    if (ep.images[t].rgb.size() != S * S * 3) throw DatasetError("image of the wrong size for '" + im.file.string() + "'");
    std::copy(ep.images[t].rgb.begin(), ep.images[t].rgb.end(), images.begin() + t * S * S * 3);
  }
  std::vector<float> motor, sensor, proprio, camera;
  for (std::size_t t = 0; t < T; ++t) {
    for (double m : ep.actions[t].motor) motor.push_back(static_cast<float>(m));
    for (double s : ep.actions[t].sensor) sensor.push_back(static_cast<float>(s));
    if (ep.proprio[t].size() != static_cast<std::size_t>(im.proprio)) throw DatasetError("proprio of the wrong size");
    proprio.insert(proprio.end(), ep.proprio[t].begin(), ep.proprio[t].end());
    camera.insert(camera.end(), {static_cast<float>(ep.camera[t].d), static_cast<float>(ep.camera[t].a), static_cast<float>(ep.camera[t].e)});
  }
  const float ret = static_cast<float>(ep.episode_return());
  const void* data[] = {images.data(), motor.data(), sensor.data(), ep.rewards.data(), proprio.data(), camera.data(), &ret};
  for (std::size_t i = 0; i < im.fields.size(); ++i) write_slab(im.dsets[i], im.fields[i].dims, im.written, im.fields[i].mem_type, data[i]);
  ++im.written;
}

void DatasetWriter::close() {
  Impl& im = *impl_;
  if (im.written != im.episodes) throw DatasetError("dataset '" + im.file.string() + "' closed with missing episodes");
  for (hid_t d : im.dsets) H5Dclose(d);
  im.dsets.clear();
  H5Fclose(im.fid);
  im.fid = -1;
  fs::rename(im.tmp, im.file);
}

namespace {

Handle open_file(const fs::path& file) {
  quiet_hdf5();
  if (!fs::exists(file)) throw DatasetError("dataset '" + file.string() + "' does not exist");
  if (H5Fis_hdf5(file.c_str()) <= 0) throw DatasetError("dataset '" + file.string() + "' is not a readable HDF5 file (truncated or foreign?)");
  Handle fid(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (fid.id < 0) throw DatasetError("dataset '" + file.string() + "' cannot be opened");
  return Handle(std::exchange(fid.id, -1), H5Fclose);
}

DatasetInfo read_info(hid_t fid, const fs::path& file) {
  if (H5Aexists(fid, "schema_version") <= 0) throw DatasetError("dataset '" + file.string() + "': not a sensorbench dataset (no schema_version)");
  const long long version = read_int_attr(fid, "schema_version", file);
  if (version != kSchemaVersion) throw DatasetError("dataset '" + file.string() + "': schema version " + std::to_string(version) + ", expected " + std::to_string(kSchemaVersion));
  DatasetInfo info;
  info.env = read_string_attr(fid, "env", file);
  info.view = read_string_attr(fid, "view", file);
  info.policy = read_string_attr(fid, "policy", file);
  info.commit = read_string_attr(fid, "commit", file);
  info.expert_hash = read_string_attr(fid, "expert_weights_fnv1a64", file);
  info.action_repeat = static_cast<int>(read_int_attr(fid, "action_repeat", file));
  info.time_limit = static_cast<int>(read_int_attr(fid, "time_limit", file));
  info.seed = static_cast<std::uint64_t>(read_int_attr(fid, "seed", file));
  return info;
}

}  // namespace

DatasetInfo read_dataset_info(const fs::path& file) {
  Handle fid = open_file(file);
  return read_info(fid, file);
}

Dataset read_dataset(const fs::path& file) {
  Handle fid = open_file(file);
  Dataset ds;
  ds.info = read_info(fid, file);
  // Shapes: take E, T, S, P from the datasets themselves, then insist that all agree.
  auto dims_of = [&](const char* name, int rank, H5T_class_t cls, std::size_t size) {
    if (H5Lexists(fid, name, H5P_DEFAULT) <= 0) throw DatasetError("dataset '" + file.string() + "': missing /" + name);
    Handle d(H5Dopen2(fid, name, H5P_DEFAULT), H5Dclose);
    Handle space(H5Dget_space(d), H5Sclose);
    Handle type(H5Dget_type(d), H5Tclose);
    if (H5Sget_simple_extent_ndims(space) != rank) throw DatasetError("dataset '" + file.string() + "': /" + name + " has rank " + std::to_string(H5Sget_simple_extent_ndims(space)) + ", expected " + std::to_string(rank));
    if (H5Tget_class(type) != cls || H5Tget_size(type) != size)
      throw DatasetError("dataset '" + file.string() + "': /" + name + " has the wrong dtype (expected " + (cls == H5T_INTEGER ? "uint8" : "float32") + ")");
    std::vector<hsize_t> dims(rank);
    H5Sget_simple_extent_dims(space, dims.data(), nullptr);
    return dims;
  };
  const auto img = dims_of("images", 5, H5T_INTEGER, 1);
  const hsize_t E = img[0], T1 = img[1], S = img[2];
  if (img[3] != S || img[4] != 3) throw DatasetError("dataset '" + file.string() + "': /images must be [E, T+1, S, S, 3]");
  if (T1 < 2) throw DatasetError("dataset '" + file.string() + "': episodes are empty");
  const auto proprio_dims = dims_of("proprio", 3, H5T_FLOAT, 4);
  const std::vector<std::pair<const char*, std::vector<hsize_t>>> expected = {
      {"motor_actions", {E, T1, static_cast<hsize_t>(sim::kMotorDims)}}, {"sensor_actions", {E, T1, static_cast<hsize_t>(sim::kSensorDims)}},
      {"rewards", {E, T1}},                                                 {"proprio", {E, T1, proprio_dims[2]}},
      {"camera", {E, T1, 3}},                                               {"returns", {E}}};
  for (const auto& [name, want] : expected) {
    const auto got = dims_of(name, static_cast<int>(want.size()), H5T_FLOAT, 4);
    if (got != want) throw DatasetError("dataset '" + file.string() + "': /" + name + " has a shape that does not match /images");
  }
  auto read_all = [&](const char* name, hid_t mem_type, void* out) {
    Handle d(H5Dopen2(fid, name, H5P_DEFAULT), H5Dclose);
    if (H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0) throw DatasetError("dataset '" + file.string() + "': /" + name + " is unreadable (truncated file?)");
  };
  const std::size_t P = proprio_dims[2];
  std::vector<std::uint8_t> images(E * T1 * S * S * 3);
  std::vector<float> motor(E * T1 * sim::kMotorDims), sensor(E * T1 * sim::kSensorDims), rewards(E * T1), proprio(E * T1 * P), camera(E * T1 * 3);
  read_all("images", H5T_NATIVE_UINT8, images.data());
  read_all("motor_actions", H5T_NATIVE_FLOAT, motor.data());
  read_all("sensor_actions", H5T_NATIVE_FLOAT, sensor.data());
  read_all("rewards", H5T_NATIVE_FLOAT, rewards.data());
  read_all("proprio", H5T_NATIVE_FLOAT, proprio.data());
  read_all("camera", H5T_NATIVE_FLOAT, camera.data());
  ds.image_size = static_cast<int>(S);
  ds.episodes.resize(E);
  const std::size_t frame = S * S * 3;
  for (std::size_t e = 0; e < E; ++e) {
    Episode& ep = ds.episodes[e];
    for (std::size_t t = 0; t < T1; ++t) {
      const std::size_t i = e * T1 + t;
      sim::Image im;
      im.width = im.height = static_cast<int>(S);
      im.rgb.assign(images.begin() + i * frame, images.begin() + (i + 1) * frame);
      ep.images.push_back(std::move(im));
      sim::Action a;
      for (int k = 0; k < sim::kMotorDims; ++k) a.motor[k] = motor[i * sim::kMotorDims + k];
      for (int k = 0; k < sim::kSensorDims; ++k) a.sensor[k] = sensor[i * sim::kSensorDims + k];
      ep.actions.push_back(a);
      ep.rewards.push_back(rewards[i]);
      ep.proprio.emplace_back(proprio.begin() + i * P, proprio.begin() + (i + 1) * P);
      ep.camera.push_back({camera[i * 3], camera[i * 3 + 1], camera[i * 3 + 2]});
    }
  }
  return ds;
}

}  // namespace sb::agents
