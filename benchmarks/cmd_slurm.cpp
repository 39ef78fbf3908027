// `sensorbench slurm`: being written (issue 6/7); registered early so the registry lines exist.
#include "benchmarks/cli_error.hpp"
#include "benchmarks/commands.hpp"

namespace sb::bench {

void add_slurm_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("slurm", "(not implemented yet)");
  cmd->callback([] { throw UsageError("'slurm' is not implemented yet"); });
}

}  // namespace sb::bench
