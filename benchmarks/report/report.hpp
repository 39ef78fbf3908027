// Comparison reports regenerated from run directories only: final.csv, seeds.csv, curves.csv,
// consistency.csv (beside the paper's Table 1), the ablation and robustness tables, and figures.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace sb::bench {

// One finished run directory <root>/<env>/<method>/<view>/seed<k>, its eval.csv read in.
struct RunRecord {
  std::string env{}, method{}, view{};
  int seed = 0;
  std::filesystem::path dir{};
  bool privileged = false;  // the learner saw true states (DisentanGAIL's default)
  struct Eval {
    long env_step;
    double return_mean, return_std;
    int episodes;
    double view_error_start, view_error_final, camera_d, camera_a, camera_e;
  };
  std::vector<Eval> evals{};
  std::vector<double> final_episodes{};  // the last evaluation's per-episode returns (eval_episodes.csv; empty for older runs)
  std::map<long, std::vector<double>> episodes_by_step{};  // every evaluation's, by env step (the same file)
  // The method the run trained, from its config.json, when its directory names it otherwise
  // (e.g. disentangail-pixels, DisentanGAIL with its image learner); empty: `method`.
  std::string trained_method{};
  const std::string& trained() const { return trained_method.empty() ? method : trained_method; }
};

// Every finished run under `root` (= runs/<name>); unfinished or broken ones are counted in
// `skipped` and left out. Sorted by (env, method order, view, seed).
std::vector<RunRecord> find_finished_runs(const std::filesystem::path& root, int* skipped);

// Mean and pooled standard deviation over all episodes of several evaluations
// (each given as its mean, std and episode count).
struct Pooled {
  double mean = 0, std = 0;
  int episodes = 0;
};
Pooled pool(const std::vector<RunRecord::Eval>& evals);

// The last third of a run's training: its evaluations at or after 2/3 of its last env step
// (200k-300k of a 300k run). One final evaluation of 5 episodes swings with the policy's last
// updates; the mean over these is the plateau it came from (final.csv's late_* columns).
long late_from_step(const RunRecord& run);
std::vector<double> late_returns(const RunRecord& run);  // those evaluations' mean returns

// As every report CSV prints numbers: four decimals, NaN as an empty field (fixed formatting
// keeps regenerated CSVs byte-identical and diffs readable).
std::string f4(double v);

// The expert's return for normalisation (results/experts/<env>-eval10.json), NaN if missing.
double expert_return(const std::string& env);

struct ReportRequest {
  std::filesystem::path runs = "runs";
  std::string name;
  std::filesystem::path out;  // default results/<name>
  bool figures = true;
};

// Writes the CSVs and figures; returns the number of finished runs it used.
int write_report(const ReportRequest& request);

}  // namespace sb::bench
