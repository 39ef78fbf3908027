// HDF5 datasets: a written file reads back identically; truncated, foreign or malformed files
// are rejected with a message that names the file.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "agents/dataset.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/methods.hpp"

using namespace sb::agents;
namespace fs = std::filesystem;

namespace {

Episode make_episode(int steps, int size, int proprio, int salt) {
  Episode ep;
  for (int t = 0; t <= steps; ++t) {
    sb::sim::Image img;
    img.width = img.height = size;
    img.rgb.resize(size * size * 3);
    for (std::size_t i = 0; i < img.rgb.size(); ++i) img.rgb[i] = static_cast<std::uint8_t>((i * 7 + t * 13 + salt) % 256);
    ep.images.push_back(img);
    sb::sim::Action a;
    for (int k = 0; k < 6; ++k) a.motor[k] = t == 0 ? 0.0 : std::sin(t + k + salt) * 0.5;
    ep.actions.push_back(a);
    ep.rewards.push_back(t == 0 ? 0.f : 0.25f * t);
    ep.proprio.push_back(std::vector<float>(proprio, 0.5f * t + salt));
    ep.camera.push_back({3, 90, -45});
  }
  return ep;
}

std::string error_of(const fs::path& file) {
  try {
    read_dataset(file);
  } catch (const DatasetError& e) {
    return e.what();
  }
  return "";
}

struct DatasetTest : ::testing::Test {
  fs::path dir = fs::temp_directory_path() / ("sb-ds-" + std::to_string(::getpid()));
  void SetUp() override { fs::create_directories(dir); }
  void TearDown() override { fs::remove_all(dir); }
  fs::path write(const std::string& name, int episodes = 2) {
    DatasetInfo info{"cheetah", "d3a90e-45", "expert", "abc1234", "0123456789abcdef", 2, 20, 5};
    DatasetWriter w(dir / name, info, episodes, 10, 16, 17);
    for (int e = 0; e < episodes; ++e) w.add(make_episode(10, 16, 17, e));
    w.close();
    return dir / name;
  }
};

}  // namespace

TEST_F(DatasetTest, RoundTrip) {
  const fs::path file = write("demo.h5");
  const Dataset ds = read_dataset(file);
  EXPECT_EQ(ds.info.env, "cheetah");
  EXPECT_EQ(ds.info.view, "d3a90e-45");
  EXPECT_EQ(ds.info.expert_hash, "0123456789abcdef");
  EXPECT_EQ(ds.info.seed, 5u);
  EXPECT_EQ(ds.info.time_limit, 20);
  ASSERT_EQ(ds.episodes.size(), 2u);
  EXPECT_EQ(ds.steps(), 10);
  EXPECT_EQ(ds.image_size, 16);
  for (int e = 0; e < 2; ++e) {
    const Episode want = make_episode(10, 16, 17, e);
    const Episode& got = ds.episodes[e];
    for (int t = 0; t <= 10; ++t) {
      EXPECT_TRUE(got.images[t] == want.images[t]);
      for (int k = 0; k < 6; ++k) EXPECT_FLOAT_EQ(got.actions[t].motor[k], static_cast<float>(want.actions[t].motor[k]));
      EXPECT_EQ(got.proprio[t], want.proprio[t]);
      EXPECT_FLOAT_EQ(got.rewards[t], want.rewards[t]);
    }
    EXPECT_NEAR(got.episode_return(), want.episode_return(), 1e-4);
  }
  EXPECT_EQ(read_dataset_info(file).policy, "expert");
}

TEST_F(DatasetTest, TruncatedFileIsRejected) {
  const fs::path file = write("cut.h5");
  fs::resize_file(file, fs::file_size(file) / 2);
  const std::string msg = error_of(file);
  EXPECT_NE(msg.find("cut.h5"), std::string::npos) << msg;
  EXPECT_FALSE(msg.empty());
}

TEST_F(DatasetTest, ForeignFilesAreRejected) {
  std::ofstream(dir / "text.h5") << "not hdf5 at all";
  EXPECT_NE(error_of(dir / "text.h5").find("not a readable HDF5 file"), std::string::npos);
  // A valid HDF5 file that is not ours.
  const hid_t f = H5Fcreate((dir / "other.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  H5Fclose(f);
  EXPECT_NE(error_of(dir / "other.h5").find("not a sensorbench dataset"), std::string::npos);
  EXPECT_NE(error_of(dir / "missing.h5").find("does not exist"), std::string::npos);
}

TEST_F(DatasetTest, WrongShapesAndTypesAreRejected) {
  // /rewards with the wrong length.
  const fs::path file = write("shape.h5");
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  H5Ldelete(f, "rewards", H5P_DEFAULT);
  const hsize_t dims[2] = {2, 7};
  hid_t space = H5Screate_simple(2, dims, nullptr);
  H5Dclose(H5Dcreate2(f, "rewards", H5T_IEEE_F32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  H5Fclose(f);
  EXPECT_NE(error_of(file).find("/rewards has a shape"), std::string::npos) << error_of(file);
  // /camera missing.
  const fs::path file2 = write("missing.h5");
  f = H5Fopen(file2.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  H5Ldelete(f, "camera", H5P_DEFAULT);
  H5Fclose(f);
  EXPECT_NE(error_of(file2).find("missing /camera"), std::string::npos) << error_of(file2);
  // /images stored as float.
  const fs::path file3 = write("dtype.h5");
  f = H5Fopen(file3.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  H5Ldelete(f, "images", H5P_DEFAULT);
  const hsize_t idims[5] = {2, 11, 16, 16, 3};
  H5Sclose(space);
  space = H5Screate_simple(5, idims, nullptr);
  H5Dclose(H5Dcreate2(f, "images", H5T_IEEE_F32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  H5Sclose(space);
  H5Fclose(f);
  EXPECT_NE(error_of(file3).find("/images has the wrong dtype"), std::string::npos) << error_of(file3);
}

TEST_F(DatasetTest, WriterLeavesNothingBehindWhenAbandoned) {
  {
    DatasetInfo info{"walker", "d3a90e-45", "random", "x", "", 2, 20, 0};
    DatasetWriter w(dir / "half.h5", info, 3, 10, 16, 24);
    w.add(make_episode(10, 16, 24, 0));
  }  // destroyed without close()
  EXPECT_FALSE(fs::exists(dir / "half.h5"));
  EXPECT_FALSE(fs::exists(dir / "half.h5.tmp"));
}

// The dataset cache is keyed on everything that changes recorded pixels or actions: changing one
// such setting builds a new file, changing it back reuses the first one untouched.
TEST(DatasetCache, ChangingARenderSettingRebuildsChangingItBackReuses) {
  const fs::path data = fs::temp_directory_path() / ("sb-cache-" + std::to_string(::getpid()));
  fs::remove_all(data);
  ::setenv("SENSORBENCH_DATA", data.c_str(), 1);
  const auto& method = sb::bench::find_method("bc");
  auto config_with = [&](const std::vector<std::string>& sets) { return sb::bench::resolve_config(method, "cheetah", "d3a90e-45", 0, "smoke", sets); };
  const fs::path plain = sb::bench::prepare_datasets(method, config_with({}), "", true).expert_demos;
  ASSERT_TRUE(fs::exists(plain));
  const auto stamp = fs::last_write_time(plain);
  for (const std::string set : {"sim.supersample=2", "sim.lookat=\"com\"", "sim.image_size=32", "run.time_limit=60", "sim.action_repeat=4",
                                 "sim.sensor_scale=[0.5,1,1]"}) {
    SCOPED_TRACE(set);
    const fs::path changed = sb::bench::prepare_datasets(method, config_with({set}), "", true).expert_demos;
    EXPECT_NE(changed, plain);
    EXPECT_TRUE(fs::exists(changed));
  }
  EXPECT_EQ(sb::bench::prepare_datasets(method, config_with({}), "", true).expert_demos, plain);
  EXPECT_EQ(fs::last_write_time(plain), stamp);  // reused, not rebuilt
  // A different renderer output (here: the supersampled one) is a different key even with the
  // other settings equal, which is what keeps a changed renderer from reusing old files.
  sb::bench::DemoRequest a, b;
  a.env = b.env = "cheetah";
  a.policy = b.policy = "random";
  b.supersample = 2;
  EXPECT_NE(sb::bench::dataset_cache_key(a), sb::bench::dataset_cache_key(b));
  EXPECT_EQ(sb::bench::dataset_cache_key(a), sb::bench::dataset_cache_key(a));
  ::unsetenv("SENSORBENCH_DATA");
  fs::remove_all(data);
}
