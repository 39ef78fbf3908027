// `sensorbench matrix`: expands env x method x view x seed into cells and runs the unfinished
// ones, up to --jobs at a time. Each cell runs in a child process (`matrix ... --cell K`), so a
// crash fails one cell only and LibTorch's thread settings stay per cell.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <memory>
#include <thread>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/scale/matrix.hpp"
#include "benchmarks/harness/methods.hpp"

extern char** environ;

namespace sb::bench {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct MatrixOptions {
  MatrixSpec spec;
  int jobs = 1, threads = 0, cell = -1;
  bool plan = false, quiet = false;
};

std::string now_hms() {
  const std::time_t t = std::time(nullptr);
  char buf[16];
  std::strftime(buf, sizeof buf, "%H:%M:%S", std::localtime(&t));
  return buf;
}

std::string label(const Cell& c) { return c.env + "/" + c.method + "/" + c.view + "/seed" + std::to_string(c.seed); }

// Spawns `sensorbench matrix <selection> --cell K --threads T --quiet`, output into the cell's log.
pid_t spawn_cell(const MatrixSpec& spec, const Cell& cell, int threads) {
  // argv[0] names the real binary so that `ps` shows what runs; exec goes through /proc/self/exe.
  std::vector<std::string> args = {fs::read_symlink("/proc/self/exe").string(), "matrix"};
  for (const auto& a : matrix_args(spec)) args.push_back(a);
  for (const std::string& a : {std::string("--cell"), std::to_string(cell.index), std::string("--threads"), std::to_string(threads),
                               std::string("--quiet")})
    args.push_back(a);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  fs::create_directories(cell.dir);
  const std::string log = (cell.dir / "log.txt").string();
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, "/proc/self/exe", &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("cannot start a cell process: " + std::string(std::strerror(rc)));
  return pid;
}

void print_plan(const MatrixSpec& spec, const std::vector<Cell>& cells) {
  std::printf("cell\tenv\tmethod\tview\tseed\tstate\tdir\n");
  for (const auto& c : cells)
    std::printf("%d\t%s\t%s\t%s\t%d\t%s\t%s\n", c.index, c.env.c_str(), c.method.c_str(), c.view.c_str(), c.seed, to_string(cell_state(spec, c)),
                c.dir.c_str());
}

// quiet: only failures (on stderr) and nothing else.
int run_all(const MatrixSpec& spec, const std::vector<Cell>& cells, int jobs, int threads_option, bool quiet) {
  std::vector<const Cell*> queue;
  int done = 0, failed = 0, elsewhere = 0;
  for (const auto& c : cells) {
    const CellState s = cell_state(spec, c);
    if (s == CellState::kDone) ++done;
    else if (s == CellState::kRunning) ++elsewhere;
    else queue.push_back(&c);
  }
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  jobs = std::max(1, std::min<int>(jobs, static_cast<int>(queue.size())));
  // Cells share the cores evenly; LibTorch on more threads than cores only adds contention.
  const int threads = threads_option > 0 ? threads_option : std::max(1, cores / jobs);
  if (!quiet)
    std::printf("matrix %s: %zu cells (%d done, %d running elsewhere, %zu to run), %d at a time, %d thread(s) each; runs in %s\n",
              spec.name.c_str(), cells.size(), done, elsewhere, queue.size(), jobs, threads, (spec.runs / spec.name).c_str());
  // Datasets first, one at a time, so that concurrent cells find them built.
  for (const Cell* c : queue) {
    const agents::MethodInfo& method = find_method(c->method);
    if (!method.needs_expert_demos && !method.needs_prior_data) continue;
    prepare_datasets(method, resolve_config(method, c->env, c->view, c->seed, spec.preset, spec.sets), "", false);
  }
  std::map<pid_t, std::pair<const Cell*, Clock::time_point>> running;
  std::size_t next = 0;
  auto table = [&](const std::string& event) {
    if (quiet && event.rfind("FAILED", 0) != 0) return;
    std::fprintf(quiet ? stderr : stdout, "[%s] done %d/%zu  running %zu  failed %d  todo %zu  | %s\n", now_hms().c_str(), done, cells.size(), running.size(), failed,
                queue.size() - next, event.c_str());
    std::fflush(stdout);
  };
  while (next < queue.size() || !running.empty()) {
    while (next < queue.size() && static_cast<int>(running.size()) < jobs) {
      const Cell* c = queue[next++];
      running[spawn_cell(spec, *c, threads)] = {c, Clock::now()};
      table("started " + label(*c) + " (cell " + std::to_string(c->index) + ")");
    }
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) break;
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const Cell* c = it->second.first;
    const double secs = std::chrono::duration<double>(Clock::now() - it->second.second).count();
    running.erase(it);
    const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    char what[96];
    std::snprintf(what, sizeof what, " (%.0f s)", secs);
    if (rc == 0) {
      ++done;
      table("finished " + label(*c) + what);
    } else {
      ++failed;
      table("FAILED " + label(*c) + " rc " + std::to_string(rc) + what + ", see " + (c->dir / "log.txt").string());
    }
  }
  if (!quiet) {
    std::printf("\n");
    print_plan(spec, cells);
  }
  return failed == 0 ? 0 : 1;
}

void run_matrix(const MatrixOptions& o) {
  MatrixSpec spec = o.spec;
  spec.envs = split_lists(spec.envs);
  spec.methods = split_lists(spec.methods);
  spec.views = split_lists(spec.views);
  spec = complete_spec(spec);
  const std::vector<Cell> cells = expand_cells(spec);
  if (o.plan) {
    print_plan(spec, cells);
    return;
  }
  if (o.cell >= 0) {
    if (o.cell >= static_cast<int>(cells.size()))
      throw UsageError("--cell " + std::to_string(o.cell) + " is out of range (the matrix has " + std::to_string(cells.size()) + " cells)");
    std::exit(run_cell(spec, cells[o.cell], o.threads, o.quiet));
  }
  const int rc = run_all(spec, cells, o.jobs, o.threads, o.quiet);
  std::fflush(stdout);
  if (rc != 0) std::exit(rc);
}

}  // namespace

void add_matrix_command(CLI::App& app) {
  auto o = std::make_shared<MatrixOptions>();
  CLI::App* cmd = app.add_subcommand("matrix", "Run the benchmark matrix (env x method x view x seed), skipping finished cells");
  cmd->add_option("--preset", o->spec.preset, "smoke, small, paper, or a .json file")->capture_default_str();
  cmd->add_option("--name", o->spec.name, "matrix name: cells go to RUNS/NAME/... (default: the preset's name)");
  cmd->add_option("--runs", o->spec.runs, "root of the run tree")->capture_default_str();
  cmd->add_option("--envs", o->spec.envs, "comma-separated envs (default: the preset's, else walker,cheetah)");
  cmd->add_option("--methods", o->spec.methods, "comma-separated methods (default: the preset's, else the paper's seven)");
  cmd->add_option("--views", o->spec.views, "view sets (paper, hard, consistency) or specs, comma-separated (default: the preset's)");
  cmd->add_option("--seeds", o->spec.seeds, "seeds 0..N-1 per cell (default: the preset's)")->check(CLI::Range(1, 1000));
  cmd->add_option("--set", o->spec.sets, "config override for every cell, e.g. --set agent.eps0=0.3 (repeatable)");
  cmd->add_option("--variant", o->spec.variants, "a labelled variant of every cell, LABEL|key=value|... (repeatable; `ablation` passes the paper's)");
  cmd->add_option("--jobs", o->jobs, "cells at once")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--threads", o->threads, "compute threads per cell (default: cores / jobs)")->check(CLI::Range(1, 64));
  cmd->add_flag("--plan", o->plan, "print the cells and their states (tab-separated), run nothing");
  cmd->add_option("--cell", o->cell, "run only cell K in this process (for external executors)")->check(CLI::Range(0, 1000000));
  cmd->add_flag("--quiet", o->quiet, "no progress output: none from training (--cell), only failures from the scheduler");
  cmd->callback([o] { run_matrix(*o); });
}

}  // namespace sb::bench
