// `sensorbench report`: the comparison CSVs and figures of one matrix, from its run directories.
#include <memory>

#include "benchmarks/cli/commands.hpp"
#include "benchmarks/report/report.hpp"

namespace sb::bench {

void add_report_command(CLI::App& app) {
  auto o = std::make_shared<ReportRequest>();
  CLI::App* cmd = app.add_subcommand("report", "Regenerate final.csv, curves.csv, consistency.csv, ablation.csv, robustness.csv and figures of a matrix");
  cmd->add_option("--name", o->name, "matrix name (reads RUNS/NAME)")->required();
  cmd->add_option("--runs", o->runs, "root of the run tree")->capture_default_str();
  cmd->add_option("--out", o->out, "output directory (default: results/NAME in the source tree)");
  cmd->add_flag("--no-figures", [o](std::int64_t) { o->figures = false; }, "CSVs only");
  cmd->callback([o] { write_report(*o); });
}

}  // namespace sb::bench
