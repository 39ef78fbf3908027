// sensorbench: one binary, one subcommand per job. Usage errors exit 2 with one line on stderr.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

// jemalloc (linked into this binary) with decay off: big activations stay mapped between
// updates instead of being faulted in again (deps.md P2b).
extern "C" const char* malloc_conf;
const char* malloc_conf = "dirty_decay_ms:-1,muzzy_decay_ms:-1";

#include "agents/dataset.hpp"
#include "agents/learner.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/version.hpp"

namespace {
// LibTorch 1.13 runs its elementwise kernels (ELU, exp, adds, casts) at AVX2 unless
// ATEN_CPU_CAPABILITY=avx512 opts in, and it does not check the CPU when told so. On a CPU with
// AVX-512 the wider kernels make a `small` SENSOR iteration 5-7% faster
// (results/perf/issue14/pairs.csv, rows 6b1627d-avx512*). Set before the first ATen op; a value
// the user set is kept.
void prefer_avx512_kernels() {
#if defined(__x86_64__) && defined(__GNUC__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
      __builtin_cpu_supports("avx512dq"))
    setenv("ATEN_CPU_CAPABILITY", "avx512", /*overwrite=*/0);
#endif
}
}  // namespace

int main(int argc, char** argv) {
  prefer_avx512_kernels();
  // A file-size limit (ulimit -f) must fail the write that crosses it (EFBIG, then a one-line
  // error and an intact previous checkpoint), not kill the process.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{"sensorbench: third-person visual imitation with active camera control (SENSOR on Bullet)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", [] { return sb::bench::version_text(); }, "print the commit this binary was built from and its libraries");
  sb::bench::add_views_command(app);
  sb::bench::add_render_command(app);
  sb::bench::add_bench_env_command(app);
  sb::bench::add_train_command(app);
  sb::bench::add_eval_command(app);
  sb::bench::add_demos_command(app);
  sb::bench::add_methods_command(app);
  sb::bench::add_plot_command(app);
  sb::bench::add_bench_train_command(app);
  sb::bench::add_matrix_command(app);
  sb::bench::add_report_command(app);
  sb::bench::add_slurm_command(app);
  sb::bench::add_robustness_command(app);
  sb::bench::add_ablation_command(app);
  sb::bench::add_camera_study_command(app);
  sb::bench::add_screen_table_command(app);
  sb::bench::add_tune_command(app);
  sb::bench::add_mi_command(app);
  sb::bench::add_view_probe_command(app);
  // Bad input, an unwritable path, a corrupt file: one line on stderr, exit 2.
  const auto bad_input = [](const std::exception& e) {
    std::cerr << "sensorbench: error: " << e.what() << "\n";
    return 2;
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForVersion& e) {
    std::cout << e.what() << "\n";
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::ParseError& e) {
    // Subcommand --help arrives here too (CLI11 raises it from the subcommand).
    if (e.get_exit_code() == 0) {
      for (const CLI::App* sub : app.get_subcommands()) {
        std::cout << sub->help();
        return 0;
      }
      std::cout << app.help();
      return 0;
    }
    std::cerr << "sensorbench: error: " << e.what() << " (see --help)\n";
    return 2;
  } catch (const sb::bench::UsageError& e) {
    return bad_input(e);
  } catch (const sb::agents::DatasetError& e) {
    return bad_input(e);
  } catch (const sb::agents::StorageError& e) {  // a learner's file that cannot be written whole
    return bad_input(e);
  } catch (const std::filesystem::filesystem_error& e) {  // a path the user named that cannot be read or created
    return bad_input(e);
  } catch (const std::invalid_argument& e) {
    return bad_input(e);
  } catch (const std::exception& e) {
    std::cerr << "sensorbench: failed: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
