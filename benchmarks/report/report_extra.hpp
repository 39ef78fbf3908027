// The report's ablation and robustness tables (issue 6), and the camera-trajectory figure that
// `robustness` and the report share.
//
// Both tables read one matrix's directory, `matrix_dir` = <runs>/<name> (e.g. runs/ablation,
// runs/main), not the run-tree root:
//  - ablation.csv: the variant cells of that matrix, <matrix_dir>/<env>/<method>/<variant>/<view>/seed<k>
//    (each with the variant.json that `ablation` / `matrix --variant` writes);
//  - robustness.csv: the evaluations `robustness --name <name>` wrote under
//    <matrix_dir>/robustness/<env>/<method>/<train view>/seed<k>/<test view>/.
// Each table has its header even when there are no such runs. Rows are in a fixed order and
// numbers have a fixed format, so regenerating gives identical bytes.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "benchmarks/scale/matrix.hpp"
#include "sim/viewpoint.hpp"

namespace sb::bench {

struct EvalResult;  // benchmarks/run_loop.hpp

// The paper's ablation set on SENSOR in its figure order (what `sensorbench ablation` runs):
// SENSOR (the defaults: DE-(5,3), eps0 0.1), w/o SA, w/o R, w/o R&SA, w/o DE, DE-(5,1), DE-(5,5),
// DE-(10,5), eps0=0.01, eps0=1, eps0=2. eps0=0 is w/o R and eps0=0.1 is SENSOR (the same configs),
// so neither is listed twice.
const std::vector<Variant>& paper_ablation_variants();

// ablation.csv: env, method, view, variant, seeds, env_steps, return_mean, return_std,
// normalized_mean, view_error_start, view_error_final. One row per (env, method, view, variant)
// with at least one finished seed: walker before cheetah, the paper's variants in its order, then
// any others in their --variant order. As in final.csv: each seed's last evaluation, the returns pooled over all their episodes
// (pool()), normalized_mean = return_mean / the expert's return, view errors the mean over seeds,
// env_steps the fewest over the seeds, numbers with four decimals. Returns the runs it read.
int write_ablation_report(const std::filesystem::path& matrix_dir, const std::filesystem::path& out);

// robustness.csv: env, method, train_view, test_view, seed, episode, final_d, final_a, final_e,
// view_error_start, view_error_final, return (four decimals); sorted by env, method, train view,
// test view, seed, episode. Also one figure per trained policy: robustness-<env>-<method>-<train view>.png.
// Returns the episodes it read.
int write_robustness_report(const std::filesystem::path& matrix_dir, const std::filesystem::path& out);

// One camera trajectory in (d, a, e), drawn in one colour per group (e.g. per test view).
struct CameraTrack {
  std::string group;
  std::vector<sim::Viewpoint> points;
};
// Three panels, the projections d-a, a-e and d-e over the full sensor ranges, each track from a
// circle (its start) to a dot (its end); the expert view (3, 90, -45) is a black cross. Groups are
// coloured in their first-appearance order, with a legend.
cv::Mat camera_tracks_figure(const std::string& title, const std::vector<CameraTrack>& tracks);

// One policy evaluated from one test view, written to `out` (replaced whole, through a temporary
// sibling): episodes.csv (one row per episode: return, start and final camera, view errors),
// camera.csv (episode, t, d, a, e at every agent step) and summary.json.
void write_view_evaluation(const std::filesystem::path& out, const std::filesystem::path& train_run, const std::filesystem::path& source,
                           const std::string& train_view, const std::string& test_view, const EvalResult& r);

// The tracks of one robustness directory <matrix_dir>/robustness/<env>/<method>/<train view>
// (every seed and episode, grouped by test view).
std::vector<CameraTrack> read_robustness_tracks(const std::filesystem::path& train_view_dir);

}  // namespace sb::bench
