#include "benchmarks/scale/matrix.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/file_lock.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"

namespace sb::bench {

namespace fs = std::filesystem;
using json = nlohmann::json;

const char* to_string(CellState s) {
  switch (s) {
    case CellState::kTodo: return "todo";
    case CellState::kPartial: return "partial";
    case CellState::kRunning: return "running";
    case CellState::kDone: return "done";
    case CellState::kFailed: return "failed";
  }
  return "?";
}

const std::vector<std::string>& paper_methods() {
  static const std::vector<std::string> m = {"sensor", "vmail", "vmail-as", "dadac-as", "tpil", "disentangail", "bc"};
  return m;
}

std::vector<std::string> expand_view_set(const std::string& name) {
  if (name == "paper") {
    std::vector<std::string> v;
    for (const auto& nv : sim::paper_views()) v.push_back(sim::format_viewpoint(nv.view));
    return v;
  }
  if (name == "hard") return {"d5a60e-20", "d1a120e-30", "d6a50e-60", "d2a120e-60"};
  if (name == "consistency") {
    std::vector<std::string> v;
    for (const char* n : {"expert", "easy", "medium", "hard"}) v.push_back(sim::format_viewpoint(sim::parse_viewpoint(n)));
    return v;
  }
  try {
    return {sim::format_viewpoint(sim::parse_viewpoint(name))};
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string(e.what()) + " (view sets: paper, hard, consistency)");
  }
}

namespace {

std::vector<std::string> strings_of(const json& j, const std::string& key) {
  if (!j.is_array()) throw UsageError("preset key 'matrix." + key + "' must be a list of strings");
  std::vector<std::string> out;
  for (const auto& x : j) {
    if (!x.is_string()) throw UsageError("preset key 'matrix." + key + "' must be a list of strings");
    out.push_back(x);
  }
  return out;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

fs::path claim_file(const Cell& cell) { return cell.dir.string() + ".claim"; }

}  // namespace

std::string variant_dir_name(const std::string& label) {
  std::string out;
  for (const char c : label) {
    if (c == '/') continue;  // "w/o" reads "wo"
    const bool safe = std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '+' || c == '-';
    if (safe) out += c;
    else if (!out.empty() && out.back() != '-') out += '-';
  }
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out;
}

Variant parse_variant(const std::string& text) {
  Variant v;
  std::size_t start = 0;
  for (bool first = true;; first = false) {
    const std::size_t bar = text.find('|', start);
    const std::string part = text.substr(start, bar == std::string::npos ? std::string::npos : bar - start);
    if (first) v.label = part;
    else {
      parse_set(part);  // throws UsageError for a malformed line
      v.sets.push_back(part);
    }
    if (bar == std::string::npos) break;
    start = bar + 1;
  }
  v.dir = variant_dir_name(v.label);
  if (v.dir.empty() || v.dir.front() == '.') throw UsageError("bad variant '" + text + "': want LABEL or LABEL|key=value|... with a label of letters or digits");
  return v;
}

std::string format_variant(const Variant& v) {
  std::string s = v.label;
  for (const auto& set : v.sets) s += "|" + set;
  return s;
}

Variant cell_variant(const MatrixSpec& spec, const Cell& cell) {
  if (cell.variant < 0) return {};
  return parse_variant(spec.variants.at(static_cast<std::size_t>(cell.variant)));
}

json cell_config(const MatrixSpec& spec, const Cell& cell, int threads) {
  std::vector<std::string> sets = spec.sets;
  for (const auto& s : cell_variant(spec, cell).sets) sets.push_back(s);
  if (threads > 0) sets.push_back("run.threads=" + std::to_string(threads));
  return resolve_config(find_method(cell.method), cell.env, cell.view, static_cast<std::uint64_t>(cell.seed), spec.preset, sets);
}

MatrixSpec complete_spec(MatrixSpec spec) {
  const json preset = load_preset(spec.preset);
  const json m = preset.value("matrix", json::object());
  for (auto it = m.begin(); it != m.end(); ++it)
    if (it.key() != "envs" && it.key() != "methods" && it.key() != "views" && it.key() != "seeds")
      throw UsageError("unknown preset key 'matrix." + it.key() + "' in preset '" + spec.preset + "'");
  if (spec.name.empty()) spec.name = preset.value("name", fs::path(spec.preset).stem().string());
  if (spec.name.empty() || spec.name.find('/') != std::string::npos || spec.name.front() == '.')
    throw UsageError("bad matrix name '" + spec.name + "' (a plain directory name)");
  if (spec.envs.empty()) spec.envs = m.contains("envs") ? strings_of(m["envs"], "envs") : std::vector<std::string>{"walker", "cheetah"};
  if (spec.methods.empty()) spec.methods = m.contains("methods") ? strings_of(m["methods"], "methods") : paper_methods();
  if (spec.views.empty()) spec.views = m.contains("views") ? strings_of(m["views"], "views") : std::vector<std::string>{"hard"};
  if (spec.seeds == 0) spec.seeds = m.value("seeds", 1);
  if (spec.seeds < 1) throw UsageError("--seeds must be at least 1");
  for (const auto& e : spec.envs) checked_env(e);
  for (const auto& method : spec.methods) find_method(method);
  std::vector<std::string> views;
  for (const auto& v : spec.views)
    for (const auto& x : expand_view_set(v))
      if (std::find(views.begin(), views.end(), x) == views.end()) views.push_back(x);
  spec.views = views;
  // Variants: distinct directories, and every set line valid for every method (checked now
  // rather than when the cell runs).
  std::vector<std::string> dirs;
  for (const auto& text : spec.variants) {
    const Variant v = parse_variant(text);
    if (std::find(dirs.begin(), dirs.end(), v.dir) != dirs.end())
      throw UsageError("variants '" + text + "' and another share the directory name '" + v.dir + "'");
    dirs.push_back(v.dir);
    std::vector<std::string> sets = spec.sets;
    sets.insert(sets.end(), v.sets.begin(), v.sets.end());
    for (const auto& method : spec.methods)
      for (const auto& env : spec.envs) resolve_config(find_method(method), env, spec.views.front(), 0, spec.preset, sets);
  }
  return spec;
}

std::vector<Cell> expand_cells(const MatrixSpec& spec) {
  std::vector<Cell> cells;
  // A matrix without variants has one "no variant" (-1) and no variant level in its paths.
  std::vector<int> variants;
  for (int i = 0; i < static_cast<int>(spec.variants.size()); ++i) variants.push_back(i);
  if (variants.empty()) variants.push_back(-1);
  for (const auto& env : spec.envs)
    for (const auto& method : spec.methods)
      for (const int variant : variants)
        for (const auto& view : spec.views)
          for (int seed = 0; seed < spec.seeds; ++seed) {
            Cell c;
            c.index = static_cast<int>(cells.size());
            c.env = env, c.method = method, c.view = view, c.seed = seed, c.variant = variant;
            fs::path base = spec.runs / spec.name / env / method;
            if (variant >= 0) base /= parse_variant(spec.variants[static_cast<std::size_t>(variant)]).dir;
            c.dir = base / view / ("seed" + std::to_string(seed));
            cells.push_back(c);
          }
  return cells;
}

namespace {

// The state the cell's files show, ignoring claims (run_cell asks this while holding its own).
CellState state_from_files(const MatrixSpec& spec, const Cell& cell) {
  if (!fs::exists(cell.dir)) return CellState::kTodo;
  const fs::path status_file = cell.dir / "status.json";
  if (fs::exists(status_file)) {
    json status;
    try {
      status = read_json_file(status_file);
    } catch (const UsageError&) {
      return CellState::kFailed;
    }
    const std::string state = status.value("state", "");
    if (state == "failed") return CellState::kFailed;
    const long budget = cell_config(spec, cell, 0)["run"]["env_steps"];
    if (state == "finished" && status.value("total_env_steps", -1L) == budget) return CellState::kDone;
  }
  return fs::exists(cell.dir / "config.json") ? CellState::kPartial : CellState::kTodo;
}

}  // namespace

CellState cell_state(const MatrixSpec& spec, const Cell& cell) {
  if (fs::exists(claim_file(cell)) && !FileLock(claim_file(cell).string(), false).held()) return CellState::kRunning;
  return state_from_files(spec, cell);
}

std::vector<std::string> matrix_args(const MatrixSpec& spec) {
  std::vector<std::string> a = {"--preset", spec.preset, "--name", spec.name, "--runs", spec.runs.string(), "--envs", join(spec.envs),
                                "--methods", join(spec.methods), "--views", join(spec.views), "--seeds", std::to_string(spec.seeds)};
  for (const auto& s : spec.sets) {
    a.push_back("--set");
    a.push_back(s);
  }
  for (const auto& v : spec.variants) {
    a.push_back("--variant");
    a.push_back(v);
  }
  return a;
}

int run_cell(const MatrixSpec& spec, const Cell& cell, int threads, bool quiet) {
  fs::create_directories(cell.dir.parent_path());
  const FileLock claim(claim_file(cell).string(), false);
  if (!claim.held()) {
    std::fprintf(stderr, "sensorbench: cell %d (%s) is running in another process\n", cell.index, cell.dir.c_str());
    return 3;
  }
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  claim.describe("pid " + std::to_string(::getpid()) + " host " + host + "\n");
  if (state_from_files(spec, cell) == CellState::kDone) return 0;

  const json config = cell_config(spec, cell, threads);
  if (cell.variant >= 0) {
    const Variant v = cell_variant(spec, cell);
    fs::create_directories(cell.dir);
    write_json_file(cell.dir / "variant.json", {{"label", v.label}, {"sets", v.sets}, {"order", cell.variant}});
  }
  try {
    train_or_resume(config, cell.dir, quiet);
    return 0;
  } catch (const std::exception& e) {
    std::string why = e.what();
    why = why.substr(0, why.find('\n'));
    fs::create_directories(cell.dir);
    write_json_file(cell.dir / "status.json", {{"state", "failed"}, {"error", why}});
    std::fprintf(stderr, "sensorbench: cell %d (%s) failed: %s\n", cell.index, cell.dir.c_str(), why.c_str());
    return 1;
  }
}

}  // namespace sb::bench
