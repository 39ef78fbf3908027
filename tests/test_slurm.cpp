// `sensorbench slurm` without a cluster: validation of the resource strings, the generated
// array and report scripts (run by bash with a stand-in binary), and the CLI's plan handling.
// The real-Slurm end-to-end test is scripts/test-slurm.sh.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/scale/slurm.hpp"
#include "tests/test_util.hpp"

using namespace sb::bench;
namespace fs = std::filesystem;

using sb::test::error_of;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("sb-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_text(const fs::path& file) {
  std::ifstream f(file);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

SlurmJob example_job(const fs::path& dir) {
  SlurmJob job;
  job.name = "main";
  job.binary = "/bin/echo";  // the array task then prints the command it would run
  job.workdir = dir;
  job.log_dir = dir / "main.slurm" / "logs";
  job.matrix_args = {"--preset", "paper", "--name", "main", "--runs", (dir / "runs").string()};
  job.cells = {2, 5, 7};
  job.threads = 4;
  job.cpus = 8;
  job.max_parallel = 2;
  job.partition = "gpu";
  job.time = "48:00:00";
  job.mem = "32G";
  job.gres = "gpu:1";
  job.runs = dir / "runs";
  job.report_out = dir / "results" / "main";
  job.commit = "abc1234";
  return job;
}

bool has_line(const std::string& text, const std::string& line) {
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);)
    if (l == line) return true;
  return false;
}

}  // namespace

TEST(Slurm, AcceptsSlurmTimeFormats) {
  for (const char* t : {"30", "90", "30:15", "48:00:00", "0:05:00", "2-12", "2-12:30", "2-12:30:15", "UNLIMITED", "infinite"})
    EXPECT_NO_THROW(check_slurm_time(t)) << t;
}

TEST(Slurm, RejectsMalformedTimes) {
  for (const char* t : {"", "48h", "1:2:3:4", "-5", "1-", "-1:00", "1-24", "1-2-3", "10:60", "1:00:60", "1-1:60", "a", " 5", "1.5",
                        "1::2", "1234567890"})
    EXPECT_NE(error_of([&] { check_slurm_time(t); }), "") << "'" << t << "'";
  const std::string e = error_of([] { check_slurm_time("48h"); });
  EXPECT_NE(e.find("--time '48h'"), std::string::npos) << e;
  EXPECT_NE(e.find("D-HH:MM:SS"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
}

TEST(Slurm, ValidatesMemory) {
  for (const char* m : {"32G", "500", "512M", "1t", "4096K", "0"}) EXPECT_NO_THROW(check_slurm_mem(m)) << m;
  for (const char* m : {"", "G", "32GB", "1.5G", "-1G", "32 G", "32g ", "lots"}) EXPECT_NE(error_of([&] { check_slurm_mem(m); }), "") << m;
  EXPECT_NE(error_of([] { check_slurm_mem("32GB"); }).find("K, M, G or T"), std::string::npos);
}

TEST(Slurm, ValidatesGres) {
  for (const char* g : {"gpu:1", "gpu:a100:2", "gpu", "gpu:a100", "gpu:2,shard:1", "mps:100"}) EXPECT_NO_THROW(check_slurm_gres(g)) << g;
  for (const char* g : {"", ":1", "gpu:", "gpu:0", "gpu::1", "gpu:a100:", "gpu:a:b:1", "gpu:a100:x", "1gpu:1", "gpu:1,", "gpu 1"})
    EXPECT_NE(error_of([&] { check_slurm_gres(g); }), "") << g;
}

TEST(Slurm, RejectsUnknownPartitionNamingSinfo) {
  EXPECT_NO_THROW(check_slurm_partition("gpu", {"debug", "gpu"}));
  EXPECT_NO_THROW(check_slurm_partition("debug,gpu", {"debug", "gpu"}));
  const std::string e = error_of([] { check_slurm_partition("gpus", {"debug", "gpu"}); });
  EXPECT_NE(e.find("unknown partition 'gpus'"), std::string::npos) << e;
  EXPECT_NE(e.find("sinfo lists: debug, gpu"), std::string::npos) << e;
  EXPECT_NE(error_of([] { check_slurm_partition("debug,nope", {"debug"}); }), "");
}

TEST(Slurm, ArrayScriptHasOneTaskPerUnfinishedCell) {
  const fs::path dir = fresh_dir("slurm-script");
  const SlurmJob job = example_job(dir);
  const std::string s = array_script(job);
  EXPECT_EQ(s.rfind("#!/bin/bash\n", 0), 0u);
  EXPECT_TRUE(has_line(s, "#SBATCH --array=0-2%2")) << s;
  EXPECT_TRUE(has_line(s, "CELLS=(2 5 7)")) << s;
  EXPECT_TRUE(has_line(s, "#SBATCH --output=" + (job.log_dir / "%A_%a.out").string())) << s;
  for (const char* l : {"#SBATCH --requeue", "#SBATCH --partition=gpu", "#SBATCH --time=48:00:00", "#SBATCH --mem=32G", "#SBATCH --gres=gpu:1",
                        "#SBATCH --cpus-per-task=8", "#SBATCH --job-name=sb-main"})
    EXPECT_TRUE(has_line(s, l)) << l << "\n" << s;
  EXPECT_TRUE(has_line(s, "#SBATCH --chdir=" + dir.string()));

  SlurmJob plain = job;
  plain.max_parallel = 0;
  plain.gres.clear();
  plain.partition.clear();
  const std::string p = array_script(plain);
  EXPECT_TRUE(has_line(p, "#SBATCH --array=0-2")) << p;
  EXPECT_EQ(p.find("--gres"), std::string::npos);
  EXPECT_EQ(p.find("--partition"), std::string::npos);
  fs::remove_all(dir);
}

// bash runs the script as Slurm would, with a stand-in for sensorbench: task 1 must run cell 5
// with the matrix selection, the thread count and nothing else.
TEST(Slurm, ArrayTaskRunsItsCell) {
  const fs::path dir = fresh_dir("slurm-task");
  const fs::path script = dir / "matrix.sbatch";
  SlurmJob quoted = example_job(dir);
  // A stand-in that prints each argument in brackets, so that splitting would show.
  quoted.binary = dir / "args";
  std::ofstream(quoted.binary) << "#!/bin/sh\nprintf '[%s]' \"$@\"\necho\n";
  fs::permissions(quoted.binary, fs::perms::owner_all);
  // A variant has spaces, '|' and '&': it must reach the matrix as one argument, unchanged.
  const std::string variant = "w/o R&SA|agent.separate_actors=false|agent.eps0=0";
  quoted.matrix_args.insert(quoted.matrix_args.end(), {"--variant", variant});
  std::ofstream(script) << array_script(quoted);
  const ProcessResult r = run_captured({"env", "SLURM_ARRAY_TASK_ID=1", "SLURM_JOB_ID=77", "bash", script.string()});
  ASSERT_TRUE(r.started);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const std::string expected = "[matrix][--preset][paper][--name][main][--runs][" + (dir / "runs").string() + "][--variant][" + variant +
                               "][--threads][4][--cell][5]\n";
  EXPECT_NE(r.out.find("\n" + expected), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cell 5 exited with 0"), std::string::npos) << r.out;

  // A task index past the list fails instead of running some other cell.
  const ProcessResult past = run_captured({"env", "SLURM_ARRAY_TASK_ID=3", "SLURM_JOB_ID=77", "bash", script.string()});
  EXPECT_NE(past.exit_code, 0);
  EXPECT_EQ(past.out.find("--cell"), std::string::npos) << past.out;

  // Exit 3 (cell claimed by a live process elsewhere) is not a failure of this task; 1 is.
  for (const auto& [code, want] : {std::pair{3, 0}, std::pair{1, 1}}) {
    SlurmJob job = example_job(dir);
    const fs::path fake = dir / ("exit" + std::to_string(code));
    std::ofstream(fake) << "#!/bin/sh\nexit " << code << "\n";
    fs::permissions(fake, fs::perms::owner_all);
    job.binary = fake;
    std::ofstream(script) << array_script(job);
    const ProcessResult t = run_captured({"env", "SLURM_ARRAY_TASK_ID=0", "SLURM_JOB_ID=78", "bash", script.string()});
    EXPECT_EQ(t.exit_code, want) << code << ": " << t.out << t.err;
  }
  fs::remove_all(dir);
}

TEST(Slurm, ReportJobDependsOnTheArray) {
  const fs::path dir = fresh_dir("slurm-report");
  const SlurmJob job = example_job(dir);
  const std::string s = report_script(job);
  EXPECT_TRUE(has_line(s, "#SBATCH --job-name=sb-main-report")) << s;
  EXPECT_TRUE(has_line(s, "exec /bin/echo report --name main --runs " + job.runs.string() + " --out " + job.report_out.string())) << s;
  EXPECT_EQ(s.find("--array"), std::string::npos);
  EXPECT_EQ(s.find("--gres"), std::string::npos);  // the report needs no GPU
  EXPECT_EQ(report_submit_command("/x/r.sbatch", "1234"),
            (std::vector<std::string>{"sbatch", "--parsable", "--dependency=afterany:1234", "/x/r.sbatch"}));
  EXPECT_EQ(parse_sbatch_job_id("1234\n"), "1234");
  EXPECT_EQ(parse_sbatch_job_id("1234;cluster\n"), "1234");
  EXPECT_EQ(parse_sbatch_job_id("sbatch: error: Batch job submission failed\n"), "");
  fs::remove_all(dir);
}

TEST(Slurm, ShellQuoteAndProcessRunner) {
  EXPECT_EQ(shell_quote("/a/b-c_d.e"), "/a/b-c_d.e");
  EXPECT_EQ(shell_quote("it's here"), "'it'\\''s here'");
  const ProcessResult r = run_captured({"sh", "-c", "echo out; echo err >&2; exit 3"});
  EXPECT_TRUE(r.started);
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.out, "out\n");
  EXPECT_EQ(r.err, "err\n");
  EXPECT_FALSE(run_captured({"sb-no-such-program"}).started);
}

// The CLI end to end without a cluster: bad strings exit 2 with one line before anything is
// written, and the array lists exactly the cells that are not done.
TEST(Slurm, CliWritesScriptsForUnfinishedCellsOnly) {
  const fs::path dir = fresh_dir("slurm-cli");
  const std::string bin = SB_BINARY;
  const std::string base = bin + " slurm --preset smoke --envs cheetah --methods bc,trivial --runs " + (dir / "runs").string();
  const auto run = [&](const std::string& extra) { return run_captured({"sh", "-c", base + " " + extra}); };

  for (const char* bad : {"--time 1:00:61", "--mem 32GB", "--methods nope"}) {
    const ProcessResult r = run(bad);
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.out << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  EXPECT_FALSE(fs::exists(dir / "runs" / "smoke.slurm"));

  ProcessResult r = run("--time 10:00 --mem 2G --max-parallel 2");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const fs::path script = dir / "runs" / "smoke.slurm" / "matrix.sbatch";
  std::string s = read_text(script);
  EXPECT_TRUE(has_line(s, "CELLS=(0 1)")) << s;
  EXPECT_TRUE(has_line(s, "#SBATCH --array=0-1%2")) << s;
  EXPECT_TRUE(fs::exists(dir / "runs" / "smoke.slurm" / "matrix-report.sbatch"));
  EXPECT_TRUE(fs::is_directory(dir / "runs" / "smoke.slurm" / "logs"));

  // Cell 0 (cheetah/bc) marked finished at the preset's budget: only cell 1 is left.
  const fs::path cell0 = dir / "runs" / "smoke" / "cheetah" / "bc" / "d5a60e-20" / "seed0";
  fs::create_directories(cell0);
  const long budget = load_preset("smoke")["run"]["env_steps"];
  std::ofstream(cell0 / "config.json") << "{}";
  std::ofstream(cell0 / "status.json") << "{\"state\": \"finished\", \"total_env_steps\": " << budget << "}";
  r = run("");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  s = read_text(script);
  EXPECT_TRUE(has_line(s, "CELLS=(1)")) << s;
  EXPECT_TRUE(has_line(s, "#SBATCH --array=0-0")) << s;
  EXPECT_NE(r.out.find("1 done"), std::string::npos) << r.out;
  fs::remove_all(dir);
}
