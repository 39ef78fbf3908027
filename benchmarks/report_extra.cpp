// Placeholder until the ablation and robustness commands land (issue 6): writes nothing yet.
#include "benchmarks/report_extra.hpp"

namespace sb::bench {

void write_ablation_report(const std::filesystem::path&, const std::filesystem::path&) {}
void write_robustness_report(const std::filesystem::path&, const std::filesystem::path&) {}

}  // namespace sb::bench
