// Each subcommand of `sensorbench` lives in its own cmd_*.cpp and adds itself to the app here.
#pragma once

#include <CLI/CLI.hpp>

namespace sb::bench {

void add_views_command(CLI::App& app);
void add_render_command(CLI::App& app);
void add_bench_env_command(CLI::App& app);
void add_train_command(CLI::App& app);
void add_eval_command(CLI::App& app);
void add_demos_command(CLI::App& app);
void add_methods_command(CLI::App& app);
void add_plot_command(CLI::App& app);
void add_bench_train_command(CLI::App& app);
void add_matrix_command(CLI::App& app);
void add_report_command(CLI::App& app);
void add_slurm_command(CLI::App& app);
void add_robustness_command(CLI::App& app);
void add_ablation_command(CLI::App& app);
void add_camera_study_command(CLI::App& app);
void add_screen_table_command(CLI::App& app);
void add_tune_command(CLI::App& app);
void add_mi_command(CLI::App& app);
void add_view_probe_command(CLI::App& app);

}  // namespace sb::bench
