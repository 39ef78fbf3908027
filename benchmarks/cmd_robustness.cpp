// `sensorbench robustness`: being written (issue 6); registered early so the registry lines exist.
#include "benchmarks/cli_error.hpp"
#include "benchmarks/commands.hpp"

namespace sb::bench {

void add_robustness_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("robustness", "(not implemented yet)");
  cmd->callback([] { throw UsageError("'robustness' is not implemented yet"); });
}

}  // namespace sb::bench
