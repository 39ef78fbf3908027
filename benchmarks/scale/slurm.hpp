// The benchmark matrix as a Slurm job array (`sensorbench slurm`): validation of the resource
// options, the two generated sbatch scripts (the array of unfinished cells and the dependent
// report job), and a small process runner for sinfo/sbatch. The CLI is in cmd_slurm.cpp.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace sb::bench {

// Each throws UsageError with a one-line message naming the option and the accepted forms.
// Slurm's time formats: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS (or UNLIMITED/INFINITE).
void check_slurm_time(const std::string& time);
// An integer with an optional K/M/G/T suffix (Slurm's default unit is M).
void check_slurm_mem(const std::string& mem);
// Comma-separated name[:type][:count] entries, e.g. gpu:1, gpu:a100:2.
void check_slurm_gres(const std::string& gres);
// Each comma-separated partition must be one of `known` (what `sinfo -h -o %R` lists).
void check_slurm_partition(const std::string& partition, const std::vector<std::string>& known);

// Everything the two scripts say. Paths should be absolute: tasks run on other nodes.
struct SlurmJob {
  std::string name;                        // the matrix name (job names: sb-NAME, sb-NAME-report)
  std::filesystem::path binary;            // the sensorbench that tasks run
  std::filesystem::path workdir;           // --chdir of every task
  std::filesystem::path log_dir;           // per-task logs: %A_%a.out
  std::vector<std::string> matrix_args;    // the selection: --preset ... --runs ... --seeds ...
  std::vector<int> cells;                  // the unfinished cells, one array task each
  int threads = 1;                         // compute threads per cell
  int cpus = 1;                            // --cpus-per-task
  int max_parallel = 0;                    // array throttle (%MAX); 0: none
  std::string partition, time, mem, gres;  // empty: the cluster's defaults
  std::filesystem::path runs;              // for the report job
  std::filesystem::path report_out;        // where `report` writes the CSVs
  std::string data_dir;                    // SENSORBENCH_DATA for the tasks; empty: the default
  std::string commit;                      // written into the scripts' headers
};

std::string array_script(const SlurmJob& job);
std::string report_script(const SlurmJob& job);
// The command that submits the report script after the array ends (whatever its outcome).
std::vector<std::string> report_submit_command(const std::filesystem::path& report_script, const std::string& array_job_id);
// The job id from `sbatch --parsable` output ("123" or "123;cluster"); empty when there is none.
std::string parse_sbatch_job_id(const std::string& output);
// Single-quotes `s` for bash unless it is made of safe characters only.
std::string shell_quote(const std::string& s);

struct ProcessResult {
  bool started = false;  // false: the program was not found or could not be started
  int exit_code = -1;    // 128 + signal when killed
  std::string out, err;
};
// Runs argv (argv[0] searched in PATH) with stdin from /dev/null, capturing stdout and stderr.
ProcessResult run_captured(const std::vector<std::string>& argv);

}  // namespace sb::bench
