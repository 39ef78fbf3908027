// `sensorbench ablation`: the paper's ablation set (Sec. 5.2 and its appendix) as a matrix with
// variants. Each variant is a label and --set lines on one method (sensor); the cells are run
// by the matrix command itself (skip finished, resume, --jobs child processes, failures
// reported), so `matrix ... --variant ... --cell K` runs one of them anywhere.
#include <algorithm>
#include <cstdio>
#include <memory>

#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/scale/matrix.hpp"
#include "benchmarks/report/report_extra.hpp"

namespace sb::bench {

namespace {

// The paper's ablation start views: Walker from d5a60e-20, Cheetah from d1a120e-30.
std::string paper_ablation_view(const std::string& env) { return env == "cheetah" ? "d1a120e-30" : "d5a60e-20"; }

struct AblationOptions {
  std::string env = "walker", view, method = "sensor", preset = "small", name = "ablation", runs = "runs";
  std::vector<std::string> only, sets;
  int seeds = 0, jobs = 1, threads = 0;
  bool plan = false, quiet = false;
};

// The paper's set plus, where the method's defaults depart from the paper (issue 15's camera
// defaults), `paper-literal`: the paper's own form, run beside them so the departure is measured.
std::vector<Variant> ablation_variants(const std::string& method) {
  std::vector<Variant> v = paper_ablation_variants();
  const auto& literal = find_method(method).paper_literal;
  if (!literal.empty()) v.push_back({"paper-literal", literal, variant_dir_name("paper-literal")});
  return v;
}

void run_ablation(const AblationOptions& o) {
  MatrixSpec spec;
  spec.preset = o.preset;
  spec.name = o.name;
  spec.runs = o.runs;
  spec.envs = {o.env};
  spec.methods = {o.method};
  spec.views = {o.view.empty() ? paper_ablation_view(o.env) : o.view};
  spec.seeds = o.seeds;
  spec.sets = o.sets;
  const std::vector<std::string> only = split_lists(o.only);
  const std::vector<Variant> variants = ablation_variants(o.method);
  std::string known;
  for (const auto& v : variants) known += (known.empty() ? "" : ", ") + v.dir;
  for (const auto& name : only) {
    bool found = false;
    for (const auto& v : variants) found = found || v.dir == name;
    if (!found) throw UsageError("unknown ablation variant '" + name + "' (known: " + known + ")");
  }
  for (const auto& v : variants)
    if (only.empty() || std::find(only.begin(), only.end(), v.dir) != only.end()) spec.variants.push_back(format_variant(v));
  spec = complete_spec(spec);
  if (spec.views.size() != 1) throw UsageError("ablation takes one start view, got " + std::to_string(spec.views.size()));

  const std::vector<Cell> cells = expand_cells(spec);
  if (o.plan) {
    std::printf("cell\tvariant\tenv\tmethod\tview\tseed\tstate\tsets\tdir\n");
    for (const auto& c : cells) {
      const Variant v = cell_variant(spec, c);
      std::string sets;
      for (const auto& s : v.sets) sets += (sets.empty() ? "" : " ") + s;
      std::printf("%d\t%s\t%s\t%s\t%s\t%d\t%s\t%s\t%s\n", c.index, v.label.c_str(), c.env.c_str(), c.method.c_str(), c.view.c_str(), c.seed,
                  to_string(cell_state(spec, c)), sets.empty() ? "-" : sets.c_str(), c.dir.c_str());
    }
    return;
  }
  // The matrix command runs the cells: one scheduler for every kind of matrix.
  std::vector<std::string> args = {"matrix"};
  for (const auto& a : matrix_args(spec)) args.push_back(a);
  args.insert(args.end(), {"--jobs", std::to_string(o.jobs)});
  if (o.threads > 0) args.insert(args.end(), {"--threads", std::to_string(o.threads)});
  if (o.quiet) args.push_back("--quiet");
  CLI::App matrix_app;
  add_matrix_command(matrix_app);
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 parses a vector from its back
  matrix_app.parse(reversed);
}

}  // namespace

void add_ablation_command(CLI::App& app) {
  auto o = std::make_shared<AblationOptions>();
  CLI::App* cmd = app.add_subcommand(
      "ablation",
      "Run the paper's ablation set on SENSOR as matrix cells in RUNS/NAME/<env>/<method>/<variant>/<view>/seed<k>: SENSOR (DE-(5,3), "
      "eps0 0.1), w/o SA, w/o R, w/o R&SA, w/o DE, DE-(5,1), DE-(5,5), DE-(10,5), eps0=0.01, eps0=1, eps0=2 (eps0=0 is w/o R, "
      "eps0=0.1 is SENSOR), and paper-literal (the paper's reward, return, prefill and world model where the suite's camera defaults depart "
      "from them: README \"Methods\"). Finished cells are skipped, partial ones resumed; `sensorbench report --name NAME` tabulates them");
  cmd->add_option("--env", o->env, "walker or cheetah")->capture_default_str();
  cmd->add_option("--view", o->view, "start view (default: the paper's, walker d5a60e-20, cheetah d1a120e-30)");
  cmd->add_option("--method", o->method, "the method the variants modify")->capture_default_str();
  cmd->add_option("--preset", o->preset, "smoke, small, paper, or a .json file")->capture_default_str();
  cmd->add_option("--seeds", o->seeds, "seeds 0..N-1 per variant (default: the preset's)")->check(CLI::Range(1, 1000));
  cmd->add_option("--variants", o->only, "only these variants, by directory name (e.g. SENSOR,wo-SA,DE-5-1)");
  cmd->add_option("--set", o->sets, "config override for every cell (before the variant's own)");
  cmd->add_option("--jobs", o->jobs, "cells at once")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--threads", o->threads, "compute threads per cell (default: cores / jobs)")->check(CLI::Range(1, 64));
  cmd->add_option("--runs", o->runs, "root of the run tree")->capture_default_str();
  cmd->add_option("--name", o->name, "matrix name: cells go to RUNS/NAME/...")->capture_default_str();
  cmd->add_flag("--plan", o->plan, "print the cells, their variants and states (tab-separated), run nothing");
  cmd->add_flag("--quiet", o->quiet, "no progress output (failures still go to stderr)");
  cmd->callback([o] { run_ablation(*o); });
}

}  // namespace sb::bench
