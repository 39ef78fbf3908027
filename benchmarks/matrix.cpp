#include "benchmarks/matrix.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "benchmarks/cli_common.hpp"
#include "benchmarks/cli_error.hpp"
#include "benchmarks/config.hpp"
#include "benchmarks/datasets.hpp"
#include "benchmarks/file_lock.hpp"
#include "benchmarks/methods.hpp"
#include "benchmarks/run_loop.hpp"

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

json cell_config(const MatrixSpec& spec, const Cell& cell, int threads) {
  std::vector<std::string> sets = spec.sets;
  if (threads > 0) sets.push_back("run.threads=" + std::to_string(threads));
  return resolve_config(find_method(cell.method), cell.env, cell.view, static_cast<std::uint64_t>(cell.seed), spec.preset, sets);
}

fs::path claim_file(const Cell& cell) { return cell.dir.string() + ".claim"; }

}  // namespace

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
  return spec;
}

std::vector<Cell> expand_cells(const MatrixSpec& spec) {
  std::vector<Cell> cells;
  for (const auto& env : spec.envs)
    for (const auto& method : spec.methods)
      for (const auto& view : spec.views)
        for (int seed = 0; seed < spec.seeds; ++seed) {
          Cell c{static_cast<int>(cells.size()), env, method, view, seed, {}};
          c.dir = spec.runs / spec.name / env / method / view / ("seed" + std::to_string(seed));
          cells.push_back(c);
        }
  return cells;
}

CellState cell_state(const MatrixSpec& spec, const Cell& cell) {
  if (!fs::exists(cell.dir)) return CellState::kTodo;
  if (fs::exists(claim_file(cell)) && !FileLock(claim_file(cell).string(), false).held()) return CellState::kRunning;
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

std::vector<std::string> matrix_args(const MatrixSpec& spec) {
  std::vector<std::string> a = {"--preset", spec.preset, "--name", spec.name, "--runs", spec.runs.string(), "--envs", join(spec.envs),
                                "--methods", join(spec.methods), "--views", join(spec.views), "--seeds", std::to_string(spec.seeds)};
  for (const auto& s : spec.sets) {
    a.push_back("--set");
    a.push_back(s);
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
  if (cell_state(spec, cell) == CellState::kDone) return 0;

  const json config = cell_config(spec, cell, threads);
  const agents::MethodInfo& method = find_method(cell.method);
  try {
    RunRequest req;
    req.config = config;
    req.dir = cell.dir;
    req.resume = fs::exists(cell.dir / "config.json");
    req.quiet = quiet;
    req.data = prepare_datasets(method, config, "", quiet);
    run_training(req);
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
