#include "benchmarks/harness/config.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "benchmarks/harness/usage_error.hpp"

#ifndef SB_SOURCE_DIR
#define SB_SOURCE_DIR "."
#endif

namespace sb::bench {

namespace fs = std::filesystem;
using json = nlohmann::json;

json harness_defaults() {
  return {{"run",
           {{"env_steps", 100000},          // env (control) steps of training
            {"train_every", 1000},          // env steps between training calls
            {"updates_per_train", 100},     // gradient updates per call
            {"eval_every", 10000},          // env steps between evaluations
            {"eval_episodes", 5},
            {"checkpoint_every", 10000},    // env steps between checkpoints (at episode ends)
            {"log_every", 5000},            // env steps between train.csv rows
            {"time_limit", 1000},           // control steps per episode (DMC: 1000)
            {"demo_episodes", 10},          // expert episodes built on demand
            {"prior_episodes", 10},         // random-policy episodes per prior dataset
            {"threads", 1},
            {"fault_nan_at_update", 0}}},   // test-only: the learner's main loss becomes NaN at this update
          {"sim",
           {{"action_repeat", 2},
            {"image_size", 64},
            {"supersample", 1},
            {"sensor_scale", {1.0, 1.0, 1.0}},  // metres, degrees, degrees per unit action
            {"lookat", "torso"}}}};              // torso | com
}

namespace {

std::string type_name(const json& j) {
  if (j.is_boolean()) return "a boolean";
  if (j.is_number_integer()) return "an integer";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "a list";
  if (j.is_object()) return "an object";
  return "null";
}

// Whether `value` may replace `current`; integers stay integers.
bool same_kind(const json& current, const json& value) {
  if (current.is_number_integer()) return value.is_number_integer() || (value.is_number_float() && value.get<double>() == std::floor(value.get<double>()));
  if (current.is_number()) return value.is_number();
  if (current.is_array()) {
    if (!value.is_array()) return false;
    if (current.empty()) return true;
    for (const auto& v : value)
      if (!same_kind(current.front(), v)) return false;
    return true;
  }
  return std::string(current.type_name()) == value.type_name();
}

}  // namespace

void overlay(json& base, const json& over, const std::string& path) {
  if (!over.is_object()) throw UsageError("config '" + (path.empty() ? std::string("<root>") : path) + "' must be an object");
  for (auto it = over.begin(); it != over.end(); ++it) {
    const std::string key = path.empty() ? it.key() : path + "." + it.key();
    if (!base.contains(it.key())) throw UsageError("unknown config key '" + key + "'");
    json& current = base[it.key()];
    if (current.is_object()) {
      overlay(current, it.value(), key);
    } else if (!same_kind(current, it.value())) {
      throw UsageError("config key '" + key + "' must be " + type_name(current) + ", got " + it.value().dump());
    } else if (current.is_number_integer()) {
      current = static_cast<long long>(it.value().get<double>());
    } else {
      current = it.value();
    }
  }
}

json parse_set(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) throw UsageError("--set expects key=value, got '" + assignment + "'");
  const std::string key = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  json value = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) value = text;
  json root = json::object();
  json* node = &root;
  std::stringstream parts(key);
  std::string part;
  std::vector<std::string> names;
  while (std::getline(parts, part, '.')) {
    if (part.empty()) throw UsageError("--set key '" + key + "' has an empty part");
    names.push_back(part);
  }
  for (std::size_t i = 0; i + 1 < names.size(); ++i) node = &(*node)[names[i]];
  (*node)[names.back()] = value;
  return root;
}

json read_json_file(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw UsageError("cannot read '" + file.string() + "'");
  try {
    return json::parse(in);
  } catch (const json::parse_error& e) {
    throw UsageError("broken JSON in '" + file.string() + "': " + e.what());
  }
}

void write_file_atomic(const fs::path& file, const std::string& text) {
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  std::string name = ".";  // built by append: GCC 12 warns (-Wrestrict, falsely) on "." + string
  name.append(file.filename().string()).append(".tmp").append(std::to_string(::getpid()));
  const fs::path tmp = file.parent_path() / name;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw UsageError("cannot write '" + file.string() + "'");
    out << text;
    out.close();  // a full disk shows here, at the flush
    if (!out) {
      std::error_code ignored;
      fs::remove(tmp, ignored);
      throw UsageError("cannot write '" + file.string() + "' (disk full or file too large?)");
    }
  }
  fs::rename(tmp, file);
}

void write_json_file(const fs::path& file, const json& j) { write_file_atomic(file, j.dump(2) + "\n"); }

fs::path source_dir() { return SB_SOURCE_DIR; }

fs::path preset_dir() { return source_dir() / "benchmarks" / "presets"; }

std::vector<std::string> preset_names() {
  std::vector<std::string> names;
  if (fs::is_directory(preset_dir()))
    for (const auto& e : fs::directory_iterator(preset_dir()))
      if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

json load_preset(const std::string& name_or_path) {
  fs::path file = name_or_path;
  if (file.extension() != ".json") file = preset_dir() / (name_or_path + ".json");
  if (!fs::exists(file)) {
    std::string known;
    for (const auto& n : preset_names()) known += (known.empty() ? "" : ", ") + n;
    throw UsageError("unknown preset '" + name_or_path + "' (known: " + known + ")");
  }
  json preset = read_json_file(file);
  if (!preset.is_object()) throw UsageError("preset '" + file.string() + "' must be a JSON object");
  for (auto it = preset.begin(); it != preset.end(); ++it)
    if (it.key() != "name" && it.key() != "description" && it.key() != "run" && it.key() != "sim" && it.key() != "methods" &&
        it.key() != "matrix")
      throw UsageError("unknown preset key '" + it.key() + "' in '" + file.string() + "'");
  return preset;
}

json default_config(const agents::MethodInfo& method) {
  json cfg = harness_defaults();
  const json method_defaults = method.defaults();
  cfg["agent"] = method_defaults.value("agent", json::object());
  if (method_defaults.contains("run")) overlay(cfg["run"], method_defaults["run"], "run");
  return cfg;
}

json older_run_defaults(const agents::MethodInfo& method) {
  json cfg = default_config(method);
  for (const auto& s : method.paper_literal) overlay(cfg, parse_set(s));
  return cfg;
}

json resolve_config(const agents::MethodInfo& method, const std::string& env, const std::string& view, std::uint64_t seed,
                    const std::string& preset_name, const std::vector<std::string>& sets) {
  json cfg = default_config(method);
  const json preset = load_preset(preset_name);
  if (preset.contains("run")) overlay(cfg["run"], preset["run"], "run");
  if (preset.contains("sim")) overlay(cfg["sim"], preset["sim"], "sim");
  if (preset.contains("methods") && preset["methods"].contains(method.name)) {
    const json& m = preset["methods"][method.name];
    for (auto it = m.begin(); it != m.end(); ++it) {
      if (it.key() != "run" && it.key() != "agent" && it.key() != "sim")
        throw UsageError("unknown key 'methods." + method.name + "." + it.key() + "' in preset '" + preset_name + "'");
      overlay(cfg[it.key()], it.value(), it.key());
    }
  }
  for (const auto& s : sets) overlay(cfg, parse_set(s));
  const std::string lookat = cfg["sim"]["lookat"];
  if (lookat != "torso" && lookat != "com") throw UsageError("config key 'sim.lookat' must be torso or com, got '" + lookat + "'");
  for (const char* k : {"env_steps", "train_every", "eval_every", "eval_episodes", "checkpoint_every", "log_every", "time_limit", "threads"})
    if (cfg["run"][k].get<long long>() < (std::string(k) == "eval_episodes" ? 0 : 1))
      throw UsageError(std::string("config key 'run.") + k + "' must be positive");
  if (!cfg["run"]["fault_nan_at_update"].is_number_integer() || cfg["run"]["fault_nan_at_update"].get<long long>() < 0)
    throw UsageError("config key 'run.fault_nan_at_update' must be an integer >= 0");
  if (cfg["sim"]["action_repeat"].get<int>() < 1) throw UsageError("config key 'sim.action_repeat' must be positive");
  cfg["method"] = method.name;
  cfg["env"] = env;
  cfg["view"] = view;
  cfg["seed"] = seed;
  cfg["preset"] = preset.value("name", preset_name);
  return cfg;
}

}  // namespace sb::bench
