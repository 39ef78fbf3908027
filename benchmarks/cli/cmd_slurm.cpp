// `sensorbench slurm`: the benchmark matrix as a Slurm job array. It asks the matrix which cells
// are unfinished, writes an sbatch script with one array task per such cell (task i runs
// `sensorbench matrix ... --cell CELLS[i]`) and a second script for the report, which is
// submitted with --dependency=afterany on the array. With --submit it calls sbatch itself.
// Nothing runs between Slurm and the cells: a cell's claim lock and checkpoints make a task
// safe to kill, requeue or resubmit.
#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/scale/matrix.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/scale/slurm.hpp"

extern char** environ;

namespace sb::bench {

namespace fs = std::filesystem;

namespace {

bool all_digits(const std::string& s, std::size_t max_len = 9) {
  return !s.empty() && s.size() <= max_len && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

bool is_word(const std::string& s, const char* extra) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [extra](unsigned char c) { return std::isalnum(c) || (c != 0 && std::strchr(extra, c)); });
}

std::string one_line(std::string text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.pop_back();
  std::string out;
  for (const auto& line : split(text, '\n'))
    if (!line.empty()) out += (out.empty() ? "" : "; ") + line;
  return out;
}

}  // namespace

void check_slurm_time(const std::string& time) {
  const auto bad = [&](const std::string& why) {
    throw UsageError("bad --time '" + time + "': " + why + " (Slurm's forms: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS)");
  };
  std::string upper = time;
  for (auto& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (upper == "UNLIMITED" || upper == "INFINITE") return;
  std::string clock = time;
  const std::size_t dash = time.find('-');
  const bool with_days = dash != std::string::npos;
  if (with_days) {
    if (!all_digits(time.substr(0, dash))) bad("the day count must be a whole number");
    clock = time.substr(dash + 1);
  }
  const std::vector<std::string> fields = split(clock, ':');
  if (fields.size() > 3) bad("too many ':' fields");
  for (const auto& f : fields)
    if (!all_digits(f)) bad("every field must be a whole number");
  // The leading field is unbounded (90 minutes, 48:00:00), except the hours after a day count.
  if (with_days && std::stol(fields[0]) >= 24) bad("the hours after 'D-' must be below 24");
  for (std::size_t i = 1; i < fields.size(); ++i)
    if (std::stol(fields[i]) >= 60) bad("minutes and seconds must be below 60");
}

void check_slurm_mem(const std::string& mem) {
  std::string digits = mem;
  if (!digits.empty() && std::strchr("KMGTkmgt", digits.back())) digits.pop_back();
  if (!all_digits(digits, 12))
    throw UsageError("bad --mem '" + mem + "': want a whole number with an optional K, M, G or T suffix (e.g. 32G; no suffix means M)");
}

void check_slurm_gres(const std::string& gres) {
  for (const auto& entry : split(gres, ',')) {
    const auto bad = [&](const std::string& why) {
      throw UsageError("bad --gres '" + gres + "': " + why + " (want name[:type]:count, e.g. gpu:1 or gpu:a100:2)");
    };
    const std::vector<std::string> f = split(entry, ':');
    if (f.size() > 3) bad("too many ':' fields in '" + entry + "'");
    if (!is_word(f[0], "_") || !std::isalpha(static_cast<unsigned char>(f[0][0]))) bad("'" + f[0] + "' is not a resource name");
    // name:count or name:type (count 1); name:type:count.
    const std::string& last = f.back();
    const bool count_given = f.size() == 3 || (f.size() == 2 && all_digits(last));
    if (count_given && (!all_digits(last) || std::stol(last) < 1)) bad("the count must be a whole number of at least 1");
    if (f.size() == 3 || (f.size() == 2 && !count_given))
      if (!is_word(f[1], "_.-")) bad("'" + f[1] + "' is not a resource type");
  }
}

void check_slurm_partition(const std::string& partition, const std::vector<std::string>& known) {
  std::string list;
  for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
  for (const auto& p : split(partition, ','))
    if (std::find(known.begin(), known.end(), p) == known.end())
      throw UsageError("unknown partition '" + p + "' (sinfo lists: " + (list.empty() ? "none" : list) + ")");
}

std::string shell_quote(const std::string& s) {
  if (is_word(s, "_./:=,@%+-")) return s;
  std::string q = "'";
  for (const char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

namespace {

std::string directives_common(const SlurmJob& job, bool with_gres) {
  std::string s;
  s += "#SBATCH --chdir=" + job.workdir.string() + "\n";
  s += "#SBATCH --ntasks=1\n";
  if (!job.partition.empty()) s += "#SBATCH --partition=" + job.partition + "\n";
  if (!job.time.empty()) s += "#SBATCH --time=" + job.time + "\n";
  if (!job.mem.empty()) s += "#SBATCH --mem=" + job.mem + "\n";
  if (with_gres && !job.gres.empty()) s += "#SBATCH --gres=" + job.gres + "\n";
  return s;
}

std::string data_export(const SlurmJob& job) {
  return job.data_dir.empty() ? "" : "export SENSORBENCH_DATA=" + shell_quote(job.data_dir) + "\n";
}

}  // namespace

std::string array_script(const SlurmJob& job) {
  if (job.cells.empty()) throw std::invalid_argument("array_script: no cells");
  const std::size_t n = job.cells.size();
  std::string s = "#!/bin/bash\n";
  s += "# Matrix '" + job.name + "' as a Slurm job array: one task per unfinished cell (" + std::to_string(n) + ").\n";
  s += "# Written by `sensorbench slurm` (commit " + job.commit + "). Submit with: sbatch <this file>\n";
  s += "# A task that is requeued or resubmitted resumes its cell from the cell's last checkpoint.\n";
  s += "#SBATCH --job-name=sb-" + job.name + "\n";
  s += "#SBATCH --array=0-" + std::to_string(n - 1) + (job.max_parallel > 0 ? "%" + std::to_string(job.max_parallel) : "") + "\n";
  s += "#SBATCH --output=" + (job.log_dir / "%A_%a.out").string() + "\n";
  s += "#SBATCH --open-mode=append\n";
  s += "#SBATCH --requeue\n";
  s += "#SBATCH --cpus-per-task=" + std::to_string(job.cpus) + "\n";
  s += directives_common(job, true);
  s += "set -uo pipefail\n\n";
  s += "# The matrix's cell numbers (`sensorbench matrix ... --plan`), indexed by the array task id.\n";
  s += "CELLS=(";
  for (std::size_t i = 0; i < n; ++i) s += (i == 0 ? "" : i % 20 == 0 ? "\n       " : " ") + std::to_string(job.cells[i]);
  s += ")\n";
  s += "cell=${CELLS[$SLURM_ARRAY_TASK_ID]}\n";
  s += "export OMP_NUM_THREADS=" + std::to_string(job.threads) + "\n";
  s += data_export(job);
  s += "echo \"[$(date '+%F %T')] array task ${SLURM_ARRAY_TASK_ID} (job ${SLURM_JOB_ID}, restart ${SLURM_RESTART_COUNT:-0}):"
       " cell ${cell} on $(hostname)\"\n";
  s += shell_quote(job.binary.string()) + " matrix";
  for (const auto& a : job.matrix_args) s += " " + shell_quote(a);
  s += " --threads " + std::to_string(job.threads) + " --cell \"$cell\"\n";
  s += "rc=$?\n";
  s += "# 3: another live process holds the cell's claim (a task of an earlier submission); leave it to that one.\n";
  s += "if [ \"$rc\" -eq 3 ]; then echo \"cell ${cell} is running elsewhere\"; rc=0; fi\n";
  s += "echo \"[$(date '+%F %T')] cell ${cell} exited with ${rc}\"\n";
  s += "exit \"$rc\"\n";
  return s;
}

std::string report_script(const SlurmJob& job) {
  std::string s = "#!/bin/bash\n";
  s += "# Regenerates the comparison CSVs of matrix '" + job.name + "' from its finished cells.\n";
  s += "# Written by `sensorbench slurm` (commit " + job.commit + "). Submit once the array is queued:\n";
  s += "#   sbatch --dependency=afterany:<array job id> <this file>\n";
  s += "#SBATCH --job-name=sb-" + job.name + "-report\n";
  s += "#SBATCH --output=" + (job.log_dir / "report_%j.out").string() + "\n";
  s += "#SBATCH --open-mode=append\n";
  s += "#SBATCH --cpus-per-task=1\n";
  s += directives_common(job, false);
  s += "set -euo pipefail\n";
  s += "export OMP_NUM_THREADS=1\n";
  s += data_export(job);
  s += "echo \"[$(date '+%F %T')] report of matrix " + job.name + " (job ${SLURM_JOB_ID}) on $(hostname)\"\n";
  s += "exec " + shell_quote(job.binary.string()) + " report --name " + shell_quote(job.name) + " --runs " + shell_quote(job.runs.string()) +
       " --out " + shell_quote(job.report_out.string()) + "\n";
  return s;
}

std::vector<std::string> report_submit_command(const fs::path& report_script, const std::string& array_job_id) {
  return {"sbatch", "--parsable", "--dependency=afterany:" + array_job_id, report_script.string()};
}

std::string parse_sbatch_job_id(const std::string& output) {
  // --parsable prints "jobid" or "jobid;cluster" on its last line.
  std::string last;
  for (const auto& line : split(output, '\n'))
    if (!line.empty()) last = line;
  const std::string id = last.substr(0, last.find(';'));
  return all_digits(id, 12) ? id : "";
}

ProcessResult run_captured(const std::vector<std::string>& args) {
  ProcessResult r;
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    ::close(out_pipe[0]), ::close(out_pipe[1]);
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, out_pipe[1], STDOUT_FILENO);  // dup2 clears close-on-exec
  posix_spawn_file_actions_adddup2(&fa, err_pipe[1], STDERR_FILENO);
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (rc != 0) {
    ::close(out_pipe[0]), ::close(err_pipe[0]);
    r.err = std::strerror(rc);
    return r;
  }
  r.started = true;
  // Read both pipes until both close, so a chatty child never blocks on a full pipe.
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&r.out, &r.err};
  int open_pipes = 2;
  char buf[4096];
  while (open_pipes > 0) {
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t got = ::read(fds[i].fd, buf, sizeof buf);
      if (got > 0) {
        sinks[i]->append(buf, static_cast<std::size_t>(got));
      } else if (got == 0 || errno != EINTR) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open_pipes;
      }
    }
  }
  for (const auto& f : fds)
    if (f.fd >= 0) ::close(f.fd);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

namespace {

struct SlurmOptions {
  MatrixSpec spec;
  int threads = 0, cpus = 1, max_parallel = 0;
  std::string partition, time, mem, gres, out, report_out;
  bool submit = false;
};

void write_script(const fs::path& file, const std::string& text) {
  write_file_atomic(file, text);
  fs::permissions(file, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
}

// sbatch reads directive values up to whitespace; a path with spaces would be cut there.
void check_directive_path(const fs::path& p, const std::string& what) {
  const std::string s = p.string();
  if (std::any_of(s.begin(), s.end(), [](unsigned char c) { return std::isspace(c); }) || s.find('%') != std::string::npos)
    throw UsageError(what + " '" + s + "' must not contain whitespace or '%' (it goes into #SBATCH lines)");
}

// Rejects a partition the cluster does not have, asking sinfo. Without sinfo nothing can be
// checked; when sinfo cannot reach the controller, submitting is refused and writing warns.
void probe_partition(const std::string& partition, bool submit) {
  for (const auto& p : split(partition, ','))
    if (!is_word(p, "_.-")) throw UsageError("bad --partition '" + partition + "': partition names are letters, digits, '_', '.', '-'");
  const ProcessResult r = run_captured({"sinfo", "-h", "-o", "%R"});
  if (!r.started) {
    std::fprintf(stderr, "sensorbench: note: sinfo is not available here; partition '%s' was not checked\n", partition.c_str());
    return;
  }
  if (r.exit_code != 0) {
    const std::string why = "cannot check partition '" + partition + "': sinfo failed: " + one_line(r.err + r.out);
    if (submit) throw UsageError(why);
    std::fprintf(stderr, "sensorbench: warning: %s\n", why.c_str());
    return;
  }
  std::vector<std::string> known;
  for (const auto& line : split(r.out, '\n')) {
    std::string name = line;
    name.erase(std::remove_if(name.begin(), name.end(), [](unsigned char c) { return std::isspace(c); }), name.end());
    if (!name.empty() && std::find(known.begin(), known.end(), name) == known.end()) known.push_back(name);
  }
  check_slurm_partition(partition, known);
}

std::string submit(const std::vector<std::string>& command, const std::string& what) {
  const ProcessResult r = run_captured(command);
  if (!r.started) throw UsageError("cannot run sbatch (" + r.err + "): --submit needs the Slurm client on PATH");
  if (r.exit_code != 0) throw UsageError("sbatch rejected the " + what + ": " + one_line(r.err + r.out));
  const std::string id = parse_sbatch_job_id(r.out);
  if (id.empty()) throw UsageError("sbatch printed no job id for the " + what + ": " + one_line(r.out + r.err));
  return id;
}

void run_slurm(SlurmOptions o) {
  if (!o.time.empty()) check_slurm_time(o.time);
  if (!o.mem.empty()) check_slurm_mem(o.mem);
  if (!o.gres.empty()) check_slurm_gres(o.gres);

  MatrixSpec spec = o.spec;
  spec.envs = split_lists(spec.envs);
  spec.methods = split_lists(spec.methods);
  spec.views = split_lists(spec.views);
  spec.runs = fs::absolute(spec.runs).lexically_normal();
  spec = complete_spec(spec);
  if (!o.partition.empty()) probe_partition(o.partition, o.submit);

  const std::vector<Cell> cells = expand_cells(spec);
  std::vector<int> unfinished;
  int done = 0, running = 0;
  for (const auto& c : cells) {
    const CellState s = cell_state(spec, c);
    if (s == CellState::kDone) ++done;
    else if (s == CellState::kRunning) ++running;
    else unfinished.push_back(c.index);
  }
  std::printf("matrix %s: %zu cells: %d done, %d running elsewhere, %zu to run\n", spec.name.c_str(), cells.size(), done, running,
              unfinished.size());
  const fs::path report_out = fs::absolute(o.report_out.empty() ? fs::path("results") / spec.name : fs::path(o.report_out)).lexically_normal();
  if (unfinished.empty()) {
    std::printf("nothing to submit; regenerate the CSVs with: sensorbench report --name %s --runs %s --out %s\n", spec.name.c_str(),
                shell_quote(spec.runs.string()).c_str(), shell_quote(report_out.string()).c_str());
    return;
  }

  const fs::path slurm_dir = spec.runs / (spec.name + ".slurm");
  const fs::path array_file = fs::absolute(o.out.empty() ? slurm_dir / "matrix.sbatch" : fs::path(o.out)).lexically_normal();
  const fs::path report_file = array_file.parent_path() / (array_file.stem().string() + "-report.sbatch");
  SlurmJob job;
  job.name = spec.name;
  job.binary = fs::read_symlink("/proc/self/exe");
  job.workdir = fs::current_path();
  job.log_dir = slurm_dir / "logs";
  job.matrix_args = matrix_args(spec);
  job.cells = unfinished;
  job.cpus = o.cpus;
  job.threads = o.threads > 0 ? o.threads : o.cpus;
  job.max_parallel = o.max_parallel;
  job.partition = o.partition;
  job.time = o.time;
  job.mem = o.mem;
  job.gres = o.gres;
  job.runs = spec.runs;
  job.report_out = report_out;
  if (const char* d = std::getenv("SENSORBENCH_DATA"); d && *d) job.data_dir = fs::absolute(d).lexically_normal().string();
  job.commit = git_commit();
  check_directive_path(job.workdir, "the working directory");
  check_directive_path(job.log_dir, "the run tree");

  // Slurm opens --output before the task starts, so the log folder must exist already.
  fs::create_directories(job.log_dir);
  write_script(array_file, array_script(job));
  write_script(report_file, report_script(job));
  std::printf("wrote %s (%zu array tasks, logs in %s)\nwrote %s\n", array_file.c_str(), unfinished.size(), job.log_dir.c_str(),
              report_file.c_str());
  if (!o.submit) {
    std::printf("submit with: jid=$(sbatch --parsable %s) && sbatch --dependency=afterany:$jid %s\n", shell_quote(array_file.string()).c_str(),
                shell_quote(report_file.string()).c_str());
    return;
  }
  const std::string array_id = submit({"sbatch", "--parsable", array_file.string()}, "array job");
  std::printf("submitted array job %s (%zu tasks)\n", array_id.c_str(), unfinished.size());
  std::fflush(stdout);
  try {
    const std::string report_id = submit(report_submit_command(report_file, array_id), "report job");
    std::printf("submitted report job %s (runs when array job %s ends; CSVs in %s)\n", report_id.c_str(), array_id.c_str(), report_out.c_str());
  } catch (const UsageError& e) {
    throw UsageError(std::string(e.what()) + " (array job " + array_id + " is queued; submit the report later with: sbatch --dependency=afterany:" +
                     array_id + " " + report_file.string() + ")");
  }
}

}  // namespace

void add_slurm_command(CLI::App& app) {
  auto o = std::make_shared<SlurmOptions>();
  CLI::App* cmd = app.add_subcommand("slurm", "Run the benchmark matrix as a Slurm job array (one task per unfinished cell) plus a report job");
  cmd->add_option("--preset", o->spec.preset, "smoke, small, paper, or a .json file")->capture_default_str();
  cmd->add_option("--name", o->spec.name, "matrix name: cells go to RUNS/NAME/... (default: the preset's name)");
  cmd->add_option("--runs", o->spec.runs, "root of the run tree, on a filesystem every node sees")->capture_default_str();
  cmd->add_option("--envs", o->spec.envs, "comma-separated envs (default: the preset's)");
  cmd->add_option("--methods", o->spec.methods, "comma-separated methods (default: the preset's)");
  cmd->add_option("--views", o->spec.views, "view sets (paper, hard, consistency) or specs, comma-separated (default: the preset's)");
  cmd->add_option("--seeds", o->spec.seeds, "seeds 0..N-1 per cell (default: the preset's)")->check(CLI::Range(1, 1000));
  cmd->add_option("--set", o->spec.sets, "config override for every cell (repeatable)");
  cmd->add_option("--variant", o->spec.variants, "a labelled variant of every cell, LABEL|key=value|... (repeatable, as in matrix)");
  cmd->add_option("--threads", o->threads, "compute threads per cell (default: --cpus)")->check(CLI::Range(1, 64));
  cmd->add_option("--partition", o->partition, "Slurm partition(s), checked with sinfo (default: the cluster's)");
  cmd->add_option("--time", o->time, "time limit per task: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS");
  cmd->add_option("--cpus", o->cpus, "CPUs per task")->capture_default_str()->check(CLI::Range(1, 100000));
  cmd->add_option("--mem", o->mem, "memory per task: an integer with an optional K/M/G/T suffix, e.g. 32G");
  cmd->add_option("--gres", o->gres, "generic resources per task: name[:type]:count, e.g. gpu:1");
  cmd->add_option("--max-parallel", o->max_parallel, "at most this many tasks at once (the array's %MAX)")->check(CLI::Range(1, 100000));
  cmd->add_option("--out", o->out, "the array script (default: RUNS/NAME.slurm/matrix.sbatch; the report script goes beside it)");
  cmd->add_option("--report-out", o->report_out, "where the report job writes the CSVs (default: results/NAME)");
  cmd->add_flag("--submit", o->submit, "submit both scripts with sbatch and print the job ids");
  cmd->callback([o] { run_slurm(*o); });
}

}  // namespace sb::bench
