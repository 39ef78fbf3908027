// The report's ablation and robustness tables (issue 6), read from their own run trees.
#pragma once

#include <filesystem>

namespace sb::bench {

// Writes <out>/ablation.csv from the ablation runs under <runs> and <out>/robustness.csv from
// the robustness evaluations under <runs>; each table has its header even when no such runs exist.
void write_ablation_report(const std::filesystem::path& runs, const std::filesystem::path& out);
void write_robustness_report(const std::filesystem::path& runs, const std::filesystem::path& out);

}  // namespace sb::bench
