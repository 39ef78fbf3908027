#include "benchmarks/report/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "agents/dataset.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/image_io.hpp"
#include "benchmarks/scale/matrix.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/report/calibration.hpp"
#include "benchmarks/report/goal.hpp"
#include "benchmarks/report/plot.hpp"
#include "benchmarks/report/statistics.hpp"
#include "benchmarks/report/report_extra.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/harness/stats.hpp"
#include "sim/viewpoint.hpp"

namespace sb::bench {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// A method keeps its colour in every figure (its place among the registered methods), and the
// expert's dashed lines are near-black, apart from every method's.
const cv::Scalar kExpertColour(20, 20, 20);
cv::Scalar method_colour(const std::string& method) {
  const auto& all = methods();
  const auto it = std::find_if(all.begin(), all.end(), [&](const agents::MethodInfo& m) { return m.name == method; });
  return palette(static_cast<int>(it - all.begin()));
}

// A method that is no longer registered is not flagged (its rows still show).
bool is_privileged(const std::string& method, const json& agent) {
  for (const auto& m : methods())
    if (m.name == method) return m.privileged(agent);
  return false;
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int method_rank(const std::string& m) {
  const auto& order = paper_methods();
  const auto it = std::find(order.begin(), order.end(), m);
  return it == order.end() ? static_cast<int>(order.size()) : static_cast<int>(it - order.begin());
}

int view_rank(const std::string& v) {
  const auto& views = sim::paper_views();
  for (std::size_t i = 0; i < views.size(); ++i)
    if (sim::format_viewpoint(views[i].view) == v) return static_cast<int>(i);
  return static_cast<int>(views.size());
}

std::string view_label(const std::string& v) {
  for (const auto& nv : sim::paper_views())
    if (sim::format_viewpoint(nv.view) == v) return nv.label;
  return v;
}

double num(const std::string& s) { return s.empty() ? kNaN : std::stod(s); }

std::vector<RunRecord::Eval> read_evals(const fs::path& file) {
  const auto rows = read_csv(file);
  if (rows.empty()) throw UsageError("empty '" + file.string() + "'");
  const auto& h = rows[0];
  auto col = [&](const std::string& name) {
    const auto it = std::find(h.begin(), h.end(), name);
    if (it == h.end()) throw UsageError("'" + file.string() + "' has no column '" + name + "'");
    return static_cast<std::size_t>(it - h.begin());
  };
  const std::size_t step = col("env_step"), rm = col("return_mean"), rs = col("return_std"), ep = col("episodes"), es = col("view_error_start"),
                    ef = col("view_error_final"), cd = col("camera_d"), ca = col("camera_a"), ce = col("camera_e");
  std::vector<RunRecord::Eval> out;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& r = rows[i];
    if (r.size() < h.size()) throw UsageError("short row in '" + file.string() + "'");
    out.push_back({std::stol(r[step]), num(r[rm]), num(r[rs]), std::stoi(r[ep]), num(r[es]), num(r[ef]), num(r[cd]), num(r[ca]), num(r[ce])});
  }
  return out;
}

// Every evaluation's per-episode returns by env step (none when the file is absent: runs made
// before eval_episodes.csv).
std::map<long, std::vector<double>> read_episode_returns(const fs::path& file) {
  std::map<long, std::vector<double>> out;
  if (!fs::exists(file)) return out;
  const auto rows = read_csv(file);
  for (std::size_t i = 1; i < rows.size(); ++i)
    if (rows[i].size() >= 3) out[std::stol(rows[i][0])].push_back(num(rows[i][2]));
  return out;
}

// Groups runs by (env, method, view), keeping the sorted order.
std::vector<std::vector<const RunRecord*>> groups_of(const std::vector<RunRecord>& runs) {
  std::vector<std::vector<const RunRecord*>> groups;
  for (const auto& r : runs) {
    if (groups.empty() || groups.back()[0]->env != r.env || groups.back()[0]->method != r.method || groups.back()[0]->view != r.view)
      groups.emplace_back();
    groups.back().push_back(&r);
  }
  return groups;
}

struct Final {
  long env_steps = 0;
  Pooled ret;
  IqmInterval iqm;
  double err_start = kNaN, err_final = kNaN, d = kNaN, a = kNaN, e = kNaN;
  double err_median = kNaN;  // the camera's error over the whole episode, not only at its end
  // The last third of training (late_returns), equal weights over evaluations and seeds.
  long late_from = 0;
  int late_evals = 0;
  double late_mean = kNaN;
};

// The median over agent steps of the camera's error to the expert view in each episode of the
// run's evaluation at `step` (camera.csv), averaged over those episodes; NaN without the file.
double median_view_error(const fs::path& run_dir, long step) {
  const fs::path file = run_dir / "camera.csv";
  if (!fs::exists(file)) return kNaN;
  std::map<std::string, std::vector<double>> by_episode;
  const auto rows = read_csv(file);  // env_step, episode, t, d, a, e
  for (std::size_t i = 1; i < rows.size(); ++i)
    if (rows[i].size() >= 6 && std::stol(rows[i][0]) == step)
      by_episode[rows[i][1]].push_back(sim::viewpoint_error({num(rows[i][3]), num(rows[i][4]), num(rows[i][5])}));
  std::vector<double> medians;
  for (const auto& [episode, errors] : by_episode) medians.push_back(median(errors));
  return mean_skipping_nan(medians);
}

// The last evaluation of each seed, pooled.
Final final_of(const std::vector<const RunRecord*>& group) {
  Final f;
  std::vector<RunRecord::Eval> last;
  std::vector<double> es, ef, d, a, e, em;
  std::vector<std::vector<double>> episodes;
  f.env_steps = std::numeric_limits<long>::max();
  for (const RunRecord* r : group) {
    const auto& x = r->evals.back();
    episodes.push_back(r->final_episodes);
    last.push_back(x);
    f.env_steps = std::min(f.env_steps, x.env_step);
    es.push_back(x.view_error_start), ef.push_back(x.view_error_final), d.push_back(x.camera_d), a.push_back(x.camera_a), e.push_back(x.camera_e);
    em.push_back(median_view_error(r->dir, x.env_step));
  }
  f.err_median = mean_skipping_nan(em);
  std::vector<double> late;
  for (const RunRecord* r : group) {
    f.late_from = std::max(f.late_from, late_from_step(*r));
    const auto v = late_returns(*r);
    late.insert(late.end(), v.begin(), v.end());
  }
  f.late_evals = static_cast<int>(late.size());
  f.late_mean = mean_skipping_nan(late);
  f.ret = pool(last);
  f.iqm = iqm_interval(episodes);
  f.err_start = mean_skipping_nan(es), f.err_final = mean_skipping_nan(ef), f.d = mean_skipping_nan(d), f.a = mean_skipping_nan(a), f.e = mean_skipping_nan(e);
  return f;
}

struct CurvePoint {
  long step;
  int seeds;
  Pooled ret;
  double err_final;
  IqmInterval iqm;  // over the seeds' episodes at this step
};

std::vector<CurvePoint> curve_of(const std::vector<const RunRecord*>& group) {
  std::map<long, std::vector<RunRecord::Eval>> at;
  std::map<long, std::vector<std::vector<double>>> episodes;
  for (const RunRecord* r : group)
    for (const auto& x : r->evals) {
      at[x.env_step].push_back(x);
      const auto e = r->episodes_by_step.find(x.env_step);
      episodes[x.env_step].push_back(e == r->episodes_by_step.end() ? std::vector<double>{} : e->second);
    }
  std::vector<CurvePoint> out;
  for (const auto& [step, evals] : at) {
    std::vector<double> ef;
    for (const auto& x : evals) ef.push_back(x.view_error_final);
    out.push_back({step, static_cast<int>(evals.size()), pool(evals), mean_skipping_nan(ef), iqm_interval(episodes[step])});
  }
  return out;
}

void write_final_csv(const std::vector<RunRecord>& runs, const fs::path& out) {
  std::ostringstream s;
  s << "env,method,view,seeds,env_steps,return_mean,return_std,normalized_mean,view_error_start,view_error_final,"
       "view_label,expert_return,episodes,camera_d,camera_a,camera_e,privileged,iqm,iqm_ci_low,iqm_ci_high,interval,view_error_median,"
       "late_from_step,late_evals,late_return_mean\n";
  for (const auto& g : groups_of(runs)) {
    const Final f = final_of(g);
    const double expert = expert_return(g[0]->env);
    s << g[0]->env << ',' << g[0]->method << ',' << g[0]->view << ',' << g.size() << ',' << f.env_steps << ',' << f4(f.ret.mean) << ','
      << f4(f.ret.std) << ',' << f4(f.ret.mean / expert) << ',' << f4(f.err_start) << ',' << f4(f.err_final) << ',' << view_label(g[0]->view)
      << ',' << f4(expert) << ',' << f.ret.episodes << ',' << f4(f.d) << ',' << f4(f.a) << ',' << f4(f.e) << ',' << (g[0]->privileged ? 1 : 0)
      << ',' << f4(f.iqm.iqm) << ',' << (f.iqm.has_interval ? f4(f.iqm.low) : "") << ',' << (f.iqm.has_interval ? f4(f.iqm.high) : "") << ','
      << f.iqm.note << ',' << f4(f.err_median) << ',' << f.late_from << ',' << f.late_evals << ',' << f4(f.late_mean) << '\n';
  }
  write_file_atomic(out / "final.csv", s.str());
}

// One row per finished run, in final.csv's order: what final.csv pools over seeds, seed by seed,
// so that a seed's return is read off a report file rather than its eval.csv.
void write_seeds_csv(const std::vector<RunRecord>& runs, const fs::path& out) {
  std::ostringstream s;
  s << "env,method,view,seed,env_steps,return_mean,return_std,episodes,view_error_start,view_error_final,late_from_step,late_evals,"
       "late_return_mean\n";
  for (const auto& r : runs) {
    const auto& x = r.evals.back();
    const auto late = late_returns(r);
    s << r.env << ',' << r.method << ',' << r.view << ',' << r.seed << ',' << x.env_step << ',' << f4(x.return_mean) << ',' << f4(x.return_std)
      << ',' << x.episodes << ',' << f4(x.view_error_start) << ',' << f4(x.view_error_final) << ',' << late_from_step(r) << ',' << late.size()
      << ',' << f4(mean_skipping_nan(late)) << '\n';
  }
  write_file_atomic(out / "seeds.csv", s.str());
}

void write_curves_csv(const std::vector<RunRecord>& runs, const fs::path& out) {
  std::ostringstream s;
  s << "env,method,view,env_step,seeds,return_mean,return_std,view_error_final,iqm,iqm_ci_low,iqm_ci_high\n";
  for (const auto& g : groups_of(runs))
    for (const auto& p : curve_of(g))
      s << g[0]->env << ',' << g[0]->method << ',' << g[0]->view << ',' << p.step << ',' << p.seeds << ',' << f4(p.ret.mean) << ','
        << f4(p.ret.std) << ',' << f4(p.err_final) << ',' << f4(p.iqm.iqm) << ',' << (p.iqm.has_interval ? f4(p.iqm.low) : "") << ','
        << (p.iqm.has_interval ? f4(p.iqm.high) : "") << '\n';
  write_file_atomic(out / "curves.csv", s.str());
}

// The paper's Table 1 (results/paper/table1.csv): view label -> method -> (mean, std).
std::map<std::string, std::map<std::string, std::pair<double, double>>> paper_table1() {
  std::map<std::string, std::map<std::string, std::pair<double, double>>> t;
  const fs::path file = source_dir() / "results" / "paper" / "table1.csv";
  if (!fs::exists(file)) return t;
  const auto rows = read_csv(file);
  for (std::size_t i = 1; i < rows.size(); ++i)
    if (rows[i].size() >= 5) t[rows[i][0]][rows[i][2]] = {num(rows[i][3]), num(rows[i][4])};
  return t;
}

// Table 1's layout (initial view x {SENSOR, V-MAIL}) per env, with the paper's numbers beside.
void write_consistency_csv(const std::vector<RunRecord>& runs, const fs::path& out) {
  const auto paper = paper_table1();
  std::set<std::string> envs;
  for (const auto& r : runs) envs.insert(r.env);
  std::ostringstream s;
  s << "env,initial_view,view,sensor_seeds,sensor_mean,sensor_std,vmail_seeds,vmail_mean,vmail_std,"
       "paper_sensor_mean,paper_sensor_std,paper_vmail_mean,paper_vmail_std,sensor_minus_paper,vmail_minus_paper,"
       "sensor_iqm,sensor_iqm_ci_low,sensor_iqm_ci_high,vmail_iqm,vmail_iqm_ci_low,vmail_iqm_ci_high,sensor_late_mean,vmail_late_mean\n";
  for (const auto& env : {std::string("walker"), std::string("cheetah")}) {
    if (!envs.count(env)) continue;
    for (const char* label : {"expert", "easy", "medium", "hard"}) {
      const std::string view = sim::format_viewpoint(sim::parse_viewpoint(label));
      const std::string name = view_label(view);
      s << env << ',' << name << ',' << view;
      std::map<std::string, double> ours;
      std::string iqm_cells, late_cells;
      for (const std::string method : {"sensor", "vmail"}) {
        std::vector<const RunRecord*> g;
        for (const auto& r : runs)
          if (r.env == env && r.method == method && r.view == view) g.push_back(&r);
        const Final f = g.empty() ? Final{} : final_of(g);
        ours[method] = g.empty() ? kNaN : f.ret.mean;
        iqm_cells += "," + (g.empty() ? std::string() : f4(f.iqm.iqm)) + "," + (f.iqm.has_interval ? f4(f.iqm.low) : "") + "," +
                     (f.iqm.has_interval ? f4(f.iqm.high) : "");
        late_cells += "," + (g.empty() ? std::string() : f4(f.late_mean));
        s << ',' << g.size() << ',' << (g.empty() ? "" : f4(f.ret.mean)) << ',' << (g.empty() ? "" : f4(f.ret.std));
      }
      const auto row = paper.count(name) ? paper.at(name) : std::map<std::string, std::pair<double, double>>{};
      auto p = [&](const std::string& m) { return row.count(m) ? row.at(m) : std::pair<double, double>{kNaN, kNaN}; };
      s << ',' << f4(p("SENSOR").first) << ',' << f4(p("SENSOR").second) << ',' << f4(p("V-MAIL").first) << ',' << f4(p("V-MAIL").second) << ','
        << f4(ours["sensor"] - p("SENSOR").first) << ',' << f4(ours["vmail"] - p("V-MAIL").first) << iqm_cells << late_cells << '\n';
    }
  }
  write_file_atomic(out / "consistency.csv", s.str());
}

// summary.md: final.csv and consistency.csv as markdown tables, rounded for reading (returns to
// 1 decimal, normalised returns to 3, camera errors to 2), so no table is typed by hand.
std::string md_number(const std::string& cell, int decimals) {
  if (cell.empty() || cell == "nan") return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, num(cell));
  return buf;
}

void write_summary_md(const fs::path& out, bool with_goal) {
  std::ostringstream s;
  const auto final_rows = read_csv(out / "final.csv");
  auto col = [](const std::vector<std::string>& header, const std::string& name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  s << "# Report summary\n\nWritten by `sensorbench report` from `final.csv` and `consistency.csv` beside this file; the CSVs hold every digit.\n\n";
  s << "## Final evaluation (final.csv)\n\n| env | method | start view | seeds | env steps | return | IQM [95% CI] | normalised | camera error start -> final | camera error, episode median | last third: mean return (from env step, evals) |\n"
       "|---|---|---|---|---|---|---|---|---|---|---|\n";
  if (!final_rows.empty()) {
    const auto& h = final_rows[0];
    for (std::size_t i = 1; i < final_rows.size(); ++i) {
      const auto& r = final_rows[i];
      const std::string privileged = r.at(col(h, "privileged")) == "1" ? " (privileged)" : "";
      s << "| " << r.at(col(h, "env")) << " | " << r.at(col(h, "method")) << privileged << " | " << r.at(col(h, "view_label")) << " ("
        << r.at(col(h, "view")) << ") | " << r.at(col(h, "seeds")) << " | " << r.at(col(h, "env_steps")) << " | "
        << md_number(r.at(col(h, "return_mean")), 1) << " +- " << md_number(r.at(col(h, "return_std")), 1) << " | " << md_number(r.at(col(h, "iqm")), 1)
        << (r.at(col(h, "iqm_ci_low")).empty() ? " (" + r.at(col(h, "interval")) + ")"
                                              : " [" + md_number(r.at(col(h, "iqm_ci_low")), 1) + ", " + md_number(r.at(col(h, "iqm_ci_high")), 1) + "]")
        << " | " << md_number(r.at(col(h, "normalized_mean")), 3) << " | " << md_number(r.at(col(h, "view_error_start")), 2) << " -> "
        << md_number(r.at(col(h, "view_error_final")), 2) << " | " << md_number(r.at(col(h, "view_error_median")), 2) << " | "
        << md_number(r.at(col(h, "late_return_mean")), 1) << " (" << r.at(col(h, "late_from_step")) << ", " << r.at(col(h, "late_evals")) << ") |\n";
    }
  }
  const auto cons = read_csv(out / "consistency.csv");
  s << "\n## Table 1 layout (consistency.csv): return from each initial view, ours beside the paper's\n\n"
       "The paper's Table 1 does not name its task, so its numbers stand beside both envs (`results/paper/table1.csv`).\n\n"
       "| env | initial view | SENSOR (seeds) | V-MAIL (seeds) | SENSOR, last third | V-MAIL, last third | paper SENSOR | paper V-MAIL |\n|---|---|---|---|---|---|---|---|\n";
  if (!cons.empty()) {
    const auto& h = cons[0];
    auto pm = [&](const std::vector<std::string>& r, const std::string& m, const std::string& sd) {
      return md_number(r.at(col(h, m)), 1) + " +- " + md_number(r.at(col(h, sd)), 1);
    };
    for (std::size_t i = 1; i < cons.size(); ++i) {
      const auto& r = cons[i];
      s << "| " << r.at(col(h, "env")) << " | " << r.at(col(h, "initial_view")) << " | " << pm(r, "sensor_mean", "sensor_std") << " ("
        << r.at(col(h, "sensor_seeds")) << ") | " << pm(r, "vmail_mean", "vmail_std") << " (" << r.at(col(h, "vmail_seeds")) << ") | "
        << md_number(r.at(col(h, "sensor_late_mean")), 1) << " | " << md_number(r.at(col(h, "vmail_late_mean")), 1) << " | "
        << pm(r, "paper_sensor_mean", "paper_sensor_std") << " | " << pm(r, "paper_vmail_mean", "paper_vmail_std") << " |\n";
    }
  }
  if (with_goal) {
    const auto goal = read_csv(out / "goal.csv");
    s << "\n## The goal (goal.csv, issue 18): each ratio, its 95% interval over seeds, and whether it holds\n\n"
         "| env | claim | subject | reference | target | seeds | env steps | value [95% CI] | met | value over the last third |\n|---|---|---|---|---|---|---|---|---|---|\n";
    const auto& h = goal.at(0);
    for (std::size_t i = 1; i < goal.size(); ++i) {
      const auto& r = goal[i];
      auto c = [&](const std::string& name) { return r.at(col(h, name)); };
      const std::string ci = c("ci_low").empty() ? "" : " [" + md_number(c("ci_low"), 2) + ", " + md_number(c("ci_high"), 2) + "]";
      const std::string met = c("met").empty() ? "- (" + c("note") + ")" : std::string(c("met") == "1" ? "yes" : "no") + (c("ci_clears") == "1" ? ", whole interval" : "");
      s << "| " << c("env") << " | " << c("claim") << " | " << c("subject") << " | " << c("reference") << " | " << c("comparison") << " "
        << md_number(c("target"), 2) << " | " << c("seeds") << " | " << (c("env_steps").empty() ? "-" : c("env_steps")) << " | "
        << md_number(c("value"), 3) << ci << " | " << met << " | " << md_number(c("late_value"), 3) << " |\n";
    }
  }
  write_file_atomic(out / "summary.md", s.str());
}

// Learning curves per env and view (mean +- pooled std, or the IQM and its 95% interval where
// every point has one), the expert and BC as dashed lines;
// the camera's final error per env and view; the camera trajectory of each method's last eval.
void write_figures(const std::vector<RunRecord>& runs, const fs::path& out) {
  std::map<std::pair<std::string, std::string>, std::vector<std::vector<const RunRecord*>>> by_env_view;
  for (const auto& g : groups_of(runs)) by_env_view[{g[0]->env, g[0]->view}].push_back(g);
  for (const auto& [key, groups] : by_env_view) {
    const auto& [env, view] = key;
    Plot ret{env + " from " + view_label(view) + " (" + view + ")", "env steps", "return", {}};
    Plot err{env + " from " + view_label(view) + ": camera error at episode end", "env steps", "view error (0 = expert view)", {}};
    double x_max = 0;
    for (const auto& g : groups) {
      const auto curve = curve_of(g);
      Series s, e;
      // With an interval at every point (2+ seeds with per-episode returns): the IQM and its 95%
      // interval; otherwise the mean and the pooled std, as the label says.
      const bool intervals = !curve.empty() && std::all_of(curve.begin(), curve.end(), [](const CurvePoint& p) { return p.iqm.has_interval; });
      const std::string seeds = g.size() > 1 ? " (" + std::to_string(g.size()) + " seeds" : "";
      s.label = g[0]->method + (g[0]->privileged ? " (privileged state)" : "") + (seeds.empty() ? "" : seeds + (intervals ? ", IQM, CI)" : ")"));
      e.label = g[0]->method + (g[0]->privileged ? " (privileged state)" : "") + (seeds.empty() ? "" : seeds + ")");
      s.colour = e.colour = method_colour(g[0]->method);
      for (const auto& p : curve) {
        s.x.push_back(static_cast<double>(p.step));
        if (intervals) {
          s.y.push_back(p.iqm.iqm), s.lo.push_back(p.iqm.low), s.hi.push_back(p.iqm.high);
        } else {
          s.y.push_back(p.ret.mean), s.band.push_back(p.ret.std);
        }
        e.x.push_back(static_cast<double>(p.step)), e.y.push_back(p.err_final);
        x_max = std::max(x_max, static_cast<double>(p.step));
      }
      ret.series.push_back(s);
      err.series.push_back(e);
    }
    auto hline = [&](Plot& plot, const std::string& label, double y, cv::Scalar colour) {
      if (std::isnan(y)) return;
      Series s;
      s.label = label;
      s.x = {0, x_max};
      s.y = {y, y};
      s.dashed = true;
      s.colour = colour;
      plot.series.push_back(s);
    };
    hline(ret, "expert", expert_return(env), kExpertColour);
    for (const auto& g : groups)
      if (g[0]->method == "bc") hline(ret, "BC (final)", final_of(g).ret.mean, method_colour("bc"));
    write_image(out / ("curves-" + env + "-" + view + ".png"), ret.render());
    write_image(out / ("view-error-" + env + "-" + view + ".png"), err.render());

    // Camera (d, a, e) against the agent step in the first episode of the last evaluation (seed 0).
    std::vector<cv::Mat> panels;
    const char* coords[] = {"d", "a", "e"};
    const double expert_coord[] = {sim::kExpertView.d, sim::kExpertView.a, sim::kExpertView.e};
    for (int k = 0; k < 3; ++k) {
      Plot cam{env + " from " + view + ": camera " + coords[k], "agent step", coords[k], {}};
      double t_max = 0;
      for (const auto& g : groups) {
        const fs::path file = g[0]->dir / "camera.csv";
        const long last = g[0]->evals.back().env_step;
        Series s;
        s.label = g[0]->method;
        s.colour = method_colour(g[0]->method);
        if (fs::exists(file)) {
          const auto rows = read_csv(file);  // env_step, episode, t, d, a, e
          for (std::size_t i = 1; i < rows.size(); ++i)
            if (rows[i].size() >= 6 && std::stol(rows[i][0]) == last && rows[i][1] == "0") {
              s.x.push_back(num(rows[i][2]));
              s.y.push_back(num(rows[i][3 + k]));
              t_max = std::max(t_max, s.x.back());
            }
        }
        cam.series.push_back(s);
      }
      Series ex;
      ex.label = "expert view";
      ex.x = {0, t_max};
      ex.y = {expert_coord[k], expert_coord[k]};
      ex.dashed = true;
      ex.colour = kExpertColour;
      cam.series.push_back(ex);
      panels.push_back(cam.render(480, 360));
    }
    cv::Mat row;
    cv::hconcat(panels, row);
    write_image(out / ("camera-" + env + "-" + view + ".png"), row);
  }
}

// Observation strips, expert vs trained agents: the expert demonstration's first episode and
// one deterministic episode of each method's seed-0 policy (its first eval seed), frames at
// the same agent steps, one row each.
void write_strips(const std::vector<RunRecord>& runs, const fs::path& out) {
  constexpr int kFrames = 8;
  std::map<std::pair<std::string, std::string>, std::vector<const RunRecord*>> by_env_view;
  for (const auto& r : runs)
    if (r.seed == 0) by_env_view[{r.env, r.view}].push_back(&r);
  for (const auto& [key, group] : by_env_view) {
    std::vector<cv::Mat> tiles;
    auto add_row = [&](const std::string& who, const std::vector<sim::Image>& frames) {
      if (frames.empty()) return;
      for (int k = 0; k < kFrames; ++k) {
        const std::size_t t = (frames.size() - 1) * k / (kFrames - 1);
        tiles.push_back(labelled(to_bgr(frames[t], 2), who + " t=" + std::to_string(t)));
      }
    };
    const json first = read_json_file(group[0]->dir / "config.json");
    const fs::path demos = first.value("data", json::object()).value("expert_demos", "");
    if (!demos.empty() && fs::exists(demos)) add_row("expert", agents::read_dataset(demos).episodes.at(0).images);
    for (const RunRecord* r : group) {
      const json stored = read_json_file(r->dir / "config.json");
      const json config = stored.at("resolved");
      const json data = stored.value("data", json::object());
      agents::DataPaths paths{data.value("expert_demos", ""), data.value("prior_expert_view", ""), data.value("prior_agent_view", "")};
      if (!fs::exists(r->dir / "policy.pt") || !find_method(r->trained()).needs.images) continue;  // nothing to show
      std::unique_ptr<agents::Learner> learner;
      try {
        learner = make_learner(config, paths);
        learner->import_policy(r->dir / "policy.pt");
      } catch (const std::exception& e) {  // e.g. a run of an older code version
        const std::string why = e.what();
        std::fprintf(stderr, "report: no strip row for %s: %s\n", r->dir.c_str(), why.substr(0, why.find('\n')).c_str());
        continue;
      }
      const agents::MethodInfo& method = find_method(r->trained());
      sim::Env env(make_env_config(config, method.needs));
      sim::Observation obs = env.reset(eval_episode_seed(config.at("seed").get<std::uint64_t>(), 0));
      learner->begin_episode(obs, true);
      std::vector<sim::Image> frames{obs.image};
      for (;;) {
        const sim::Step st = env.step(learner->act(obs, true));
        obs = st.obs;
        frames.push_back(obs.image);
        if (st.terminated || st.truncated) break;
      }
      add_row(r->method, frames);
    }
    if (!tiles.empty()) write_image(out / ("strip-" + key.first + "-" + key.second + ".png"), grid(tiles, kFrames));
  }
}

}  // namespace

long late_from_step(const RunRecord& run) { return run.evals.empty() ? 0 : 2 * run.evals.back().env_step / 3; }

std::vector<double> late_returns(const RunRecord& run) {
  std::vector<double> out;
  for (const auto& x : run.evals)
    if (x.env_step >= late_from_step(run)) out.push_back(x.return_mean);
  return out;
}

Pooled pool(const std::vector<RunRecord::Eval>& evals) {
  Pooled p;
  double sum = 0;
  for (const auto& e : evals) sum += e.return_mean * e.episodes, p.episodes += e.episodes;
  if (p.episodes == 0) return p;
  p.mean = sum / p.episodes;
  // Law of total variance over the episodes (each eval's std is over its own episodes).
  double var = 0;
  for (const auto& e : evals) var += e.episodes * (e.return_std * e.return_std + (e.return_mean - p.mean) * (e.return_mean - p.mean));
  p.std = std::sqrt(var / p.episodes);
  return p;
}

double expert_return(const std::string& env) {
  const fs::path file = source_dir() / "results" / "experts" / (env + "-eval10.json");
  if (!fs::exists(file)) return kNaN;
  return read_json_file(file).value("return_mean", kNaN);
}

std::string f4(double v) {
  if (std::isnan(v)) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4f", v);
  return buf;
}

std::vector<RunRecord> find_finished_runs(const fs::path& root, int* skipped) {
  std::vector<RunRecord> runs;
  int skip = 0;
  if (!fs::is_directory(root)) throw UsageError("no run tree at '" + root.string() + "'");
  for (const auto& env : fs::directory_iterator(root)) {
    if (!env.is_directory() || (env.path().filename() != "walker" && env.path().filename() != "cheetah")) continue;
    for (const auto& method : fs::directory_iterator(env.path())) {
      if (!method.is_directory()) continue;
      for (const auto& view : fs::directory_iterator(method.path())) {
        if (!view.is_directory()) continue;
        for (const auto& seed : fs::directory_iterator(view.path())) {
          const std::string s = seed.path().filename().string();
          if (!seed.is_directory() || s.rfind("seed", 0) != 0) continue;
          RunRecord r{.env = env.path().filename().string(), .method = method.path().filename().string(), .view = view.path().filename().string(), .dir = seed.path()};
          try {
            r.seed = std::stoi(s.substr(4));
            const json status = read_json_file(seed.path() / "status.json");
            if (status.value("state", "") != "finished") {
              ++skip;
              continue;
            }
            const json config = read_json_file(seed.path() / "config.json");
            const json resolved = config.value("resolved", json::object());
            if (const std::string m = resolved.value("method", r.method); m != r.method) r.trained_method = m;
            r.privileged = is_privileged(r.trained(), resolved.value("agent", json::object()));
            r.evals = read_evals(seed.path() / "eval.csv");
            if (r.evals.empty()) throw UsageError("no evaluations");
            r.episodes_by_step = read_episode_returns(seed.path() / "eval_episodes.csv");
            if (r.episodes_by_step.count(r.evals.back().env_step)) r.final_episodes = r.episodes_by_step.at(r.evals.back().env_step);
          } catch (const std::exception&) {
            ++skip;
            continue;
          }
          runs.push_back(std::move(r));
        }
      }
    }
  }
  std::sort(runs.begin(), runs.end(), [](const RunRecord& x, const RunRecord& y) {
    return std::make_tuple(x.env == "cheetah", method_rank(x.method), x.method, view_rank(x.view), x.view, x.seed) <
           std::make_tuple(y.env == "cheetah", method_rank(y.method), y.method, view_rank(y.view), y.view, y.seed);
  });
  if (skipped) *skipped = skip;
  return runs;
}

int write_report(const ReportRequest& req) {
  const fs::path root = req.runs / req.name;
  const fs::path out = req.out.empty() ? source_dir() / "results" / req.name : req.out;
  int skipped = 0;
  const std::vector<RunRecord> runs = find_finished_runs(root, &skipped);
  fs::create_directories(out);
  write_final_csv(runs, out);
  write_seeds_csv(runs, out);
  write_curves_csv(runs, out);
  write_consistency_csv(runs, out);
  const fs::path published_curves = source_dir() / "benchmarks" / "report" / "published_curves.csv";
  const int goal_rows = write_goal_report(runs, published_curves, out);
  write_summary_md(out, goal_rows > 0);
  const int calibration_rows = write_calibration_report(runs, published_curves, out);
  const int ablation_runs = write_ablation_report(root, out);
  const int robustness_episodes = write_robustness_report(root, out);
  if (req.figures) {
    write_figures(runs, out);
    write_strips(runs, out);
  }
  // Ablation cells sit one directory deeper (<variant>/<view>), so they count apart from the others.
  std::printf("report %s: %zu finished runs, %d ablation runs, %d robustness episodes (%d unfinished or unreadable left out) -> %s\n",
              req.name.c_str(), runs.size(), ablation_runs, robustness_episodes, skipped, out.c_str());
  if (calibration_rows > 0) std::printf("report %s: published.csv: %d rows against the reference curves\n", req.name.c_str(), calibration_rows);
  return static_cast<int>(runs.size());
}

}  // namespace sb::bench
