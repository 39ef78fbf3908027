#include "benchmarks/report/report_extra.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <tuple>

#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/image_io.hpp"
#include "benchmarks/report/plot.hpp"
#include "benchmarks/report/report.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/harness/stats.hpp"

namespace sb::bench {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// Directories under `dir`, sorted by name (directory order is not stable).
std::vector<fs::path> subdirs(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory() && e.path().filename().string().front() != '.') out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// A CSV as a header and rows, with columns looked up by name.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  fs::path file;

  explicit Table(const fs::path& f) : file(f) {
    auto all = read_csv(f);
    if (all.empty()) throw UsageError("'" + f.string() + "' is empty");
    header = all.front();
    rows.assign(all.begin() + 1, all.end());
    rows.erase(std::remove_if(rows.begin(), rows.end(), [&](const auto& r) { return r.size() < header.size(); }), rows.end());
  }
  std::size_t col(const std::string& name) const {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw UsageError("'" + file.string() + "' has no column '" + name + "'");
    return static_cast<std::size_t>(it - header.begin());
  }
  double num(std::size_t row, const std::string& name) const { return std::stod(rows.at(row).at(col(name))); }
};

std::string join_row(const std::vector<std::string>& fields) {
  std::string s;
  for (std::size_t i = 0; i < fields.size(); ++i) s += (i ? "," : "") + fields[i];
  return s + "\n";
}


}  // namespace

const std::vector<Variant>& paper_ablation_variants() {
  static const std::vector<Variant> v = [] {
    std::vector<Variant> out;
    auto add = [&](const std::string& label, std::vector<std::string> sets) { out.push_back({label, std::move(sets), variant_dir_name(label)}); };
    add("SENSOR", {});  // the method's defaults
    add("w/o SA", {"agent.separate_actors=false"});
    add("w/o R", {"agent.eps0=0"});  // eps0 = 0: the plain mean of the heads
    add("w/o R&SA", {"agent.separate_actors=false", "agent.eps0=0"});
    add("w/o DE", {"agent.ensemble=[1,1]"});
    add("DE-(5,1)", {"agent.ensemble=[5,1]"});
    add("DE-(5,5)", {"agent.ensemble=[5,5]"});
    add("DE-(10,5)", {"agent.ensemble=[10,5]"});
    add("eps0=0.01", {"agent.eps0=0.01"});
    add("eps0=1", {"agent.eps0=1"});
    add("eps0=2", {"agent.eps0=2"});
    return out;
  }();
  return v;
}

namespace {

// The paper's variants first, in its order; others after, by their position in their matrix.
int variant_rank(const std::string& label, int order) {
  const auto& paper = paper_ablation_variants();
  for (std::size_t i = 0; i < paper.size(); ++i)
    if (paper[i].label == label) return static_cast<int>(i);
  return static_cast<int>(paper.size()) + order;
}

}  // namespace

int write_ablation_report(const fs::path& matrix_dir, const fs::path& out) {
  struct Group {
    std::vector<RunRecord::Eval> last;  // each finished seed's last evaluation
    std::vector<double> err_start, err_final;
    long env_steps = -1;
  };
  // (cheetah after walker, env, method, view, variant rank, label), as final.csv orders envs.
  std::map<std::tuple<bool, std::string, std::string, std::string, int, std::string>, Group> groups;
  for (const auto& env : subdirs(matrix_dir))
    for (const auto& method : subdirs(env))
      for (const auto& variant : subdirs(method))
        for (const auto& view : subdirs(variant))
          for (const auto& run : subdirs(view)) {
            if (!fs::exists(run / "variant.json") || !fs::exists(run / "config.json") || !fs::exists(run / "status.json")) continue;
            if (read_json_file(run / "status.json").value("state", "") != "finished") continue;
            const Table eval(run / "eval.csv");
            if (eval.rows.empty()) continue;
            const json v = read_json_file(run / "variant.json");
            const json cfg = read_json_file(run / "config.json").at("resolved");
            const std::string e = cfg.at("env");
            Group& g = groups[{e == "cheetah", e, cfg.at("method"), cfg.at("view"), variant_rank(v.value("label", ""), v.value("order", 0)), v.value("label", variant.filename().string())}];
            const std::size_t r = eval.rows.size() - 1;
            const long steps = std::stol(eval.rows[r][eval.col("env_step")]);
            g.last.push_back({steps, eval.num(r, "return_mean"), eval.num(r, "return_std"), std::stoi(eval.rows[r][eval.col("episodes")]),
                              eval.num(r, "view_error_start"), eval.num(r, "view_error_final"), eval.num(r, "camera_d"), eval.num(r, "camera_a"),
                              eval.num(r, "camera_e")});
            g.err_start.push_back(eval.num(r, "view_error_start"));
            g.err_final.push_back(eval.num(r, "view_error_final"));
            g.env_steps = g.env_steps < 0 ? steps : std::min(g.env_steps, steps);
          }
  std::string csv = "env,method,view,variant,seeds,env_steps,return_mean,return_std,normalized_mean,view_error_start,view_error_final\n";
  int runs = 0;
  for (const auto& [key, g] : groups) {
    runs += static_cast<int>(g.last.size());
    const auto& [cheetah_last, env, method, view, order, label] = key;
    const Pooled ret = pool(g.last);
    csv += join_row({env, method, view, label, std::to_string(g.last.size()), std::to_string(g.env_steps), f4(ret.mean), f4(ret.std),
                     f4(ret.mean / expert_return(env)), f4(mean(g.err_start)), f4(mean(g.err_final))});
  }
  fs::create_directories(out);
  write_file_atomic(out / "ablation.csv", csv);
  return runs;
}

// episodes.csv (one row per episode), camera.csv (every step) and summary.json, written into a
// temporary directory that then replaces `out` whole.
void write_view_evaluation(const fs::path& out, const fs::path& train_run, const fs::path& source, const std::string& train_view,
                           const std::string& test_view, const EvalResult& r) {
  std::string name = ".";
  name.append(out.filename().string()).append(".tmp");
  const fs::path tmp = out.parent_path() / name;
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  std::string episodes = "episode,return,start_d,start_a,start_e,final_d,final_a,final_e,view_error_start,view_error_final\n";
  std::string camera = "episode,t,d,a,e\n";
  for (std::size_t k = 0; k < r.returns.size(); ++k) {
    const auto& c = r.cameras[k];
    episodes += std::to_string(k) + "," + fmt(r.returns[k]) + "," + fmt(c.front().d) + "," + fmt(c.front().a) + "," + fmt(c.front().e) + "," +
                fmt(c.back().d) + "," + fmt(c.back().a) + "," + fmt(c.back().e) + "," + fmt(sim::viewpoint_error(c.front())) + "," +
                fmt(sim::viewpoint_error(c.back())) + "\n";
    for (std::size_t t = 0; t < c.size(); ++t)
      camera += std::to_string(k) + "," + std::to_string(t) + "," + fmt(c[t].d) + "," + fmt(c[t].a) + "," + fmt(c[t].e) + "\n";
  }
  write_file_atomic(tmp / "episodes.csv", episodes);
  write_file_atomic(tmp / "camera.csv", camera);
  const sim::Viewpoint cam = r.mean_final_camera();
  write_json_file(tmp / "summary.json", {{"train_run", train_run.string()},
                                         {"source", source.string()},
                                         {"train_view", train_view},
                                         {"test_view", test_view},
                                         {"episodes", r.returns.size()},
                                         {"return_mean", r.mean()},
                                         {"return_std", r.stddev()},
                                         {"final_camera", {cam.d, cam.a, cam.e}},
                                         {"view_error_start", r.mean_view_error(false)},
                                         {"view_error_final", r.mean_view_error(true)}});
  fs::remove_all(out);
  fs::rename(tmp, out);
}

std::vector<CameraTrack> read_robustness_tracks(const fs::path& train_view_dir) {
  std::vector<CameraTrack> tracks;
  for (const auto& seed : subdirs(train_view_dir))
    for (const auto& test : subdirs(seed)) {
      if (!fs::exists(test / "camera.csv")) continue;
      const Table cam(test / "camera.csv");
      std::map<long, std::vector<sim::Viewpoint>> episodes;
      for (std::size_t r = 0; r < cam.rows.size(); ++r)
        episodes[std::stol(cam.rows[r][cam.col("episode")])].push_back({cam.num(r, "d"), cam.num(r, "a"), cam.num(r, "e")});
      for (auto& [k, points] : episodes) tracks.push_back({test.filename().string(), std::move(points)});
    }
  // Group colours follow the test views' order, not the seeds'.
  std::stable_sort(tracks.begin(), tracks.end(), [](const CameraTrack& a, const CameraTrack& b) { return a.group < b.group; });
  return tracks;
}

int write_robustness_report(const fs::path& matrix_dir, const fs::path& out) {
  struct Row {
    std::string env, method, train, test;
    int seed;
    long episode;
    std::vector<std::string> fields;
  };
  std::vector<Row> rows;
  std::vector<std::tuple<std::string, std::string, std::string, fs::path>> figures;
  const fs::path root = matrix_dir / "robustness";
  for (const auto& env : subdirs(root))
    for (const auto& method : subdirs(env))
      for (const auto& train : subdirs(method)) {
        bool any = false;
        for (const auto& seed : subdirs(train)) {
          const std::string sname = seed.filename().string();
          if (sname.rfind("seed", 0) != 0) continue;
          for (const auto& test : subdirs(seed)) {
            if (!fs::exists(test / "episodes.csv")) continue;
            const Table ep(test / "episodes.csv");
            for (std::size_t r = 0; r < ep.rows.size(); ++r) {
              const auto& x = ep.rows[r];
              std::vector<std::string> fields;
              for (const char* c : {"final_d", "final_a", "final_e", "view_error_start", "view_error_final", "return"}) fields.push_back(f4(ep.num(r, c)));
              rows.push_back({env.filename().string(), method.filename().string(), train.filename().string(), test.filename().string(),
                              std::stoi(sname.substr(4)), std::stol(x[ep.col("episode")]), fields});
              any = true;
            }
          }
        }
        if (any) figures.emplace_back(env.filename().string(), method.filename().string(), train.filename().string(), train);
      }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
    return std::tie(a.env, a.method, a.train, a.test, a.seed, a.episode) < std::tie(b.env, b.method, b.train, b.test, b.seed, b.episode);
  });
  std::string csv = "env,method,train_view,test_view,seed,episode,final_d,final_a,final_e,view_error_start,view_error_final,return\n";
  for (const auto& r : rows) {
    std::vector<std::string> f = {r.env, r.method, r.train, r.test, std::to_string(r.seed), std::to_string(r.episode)};
    f.insert(f.end(), r.fields.begin(), r.fields.end());
    csv += join_row(f);
  }
  fs::create_directories(out);
  write_file_atomic(out / "robustness.csv", csv);
  for (const auto& [env, method, train, dir] : figures) {
    const std::string title = method + " on " + env + ", trained from " + train + ": camera from each test view";
    write_image(out / ("robustness-" + env + "-" + method + "-" + train + ".png"), camera_tracks_figure(title, read_robustness_tracks(dir)));
  }
  return static_cast<int>(rows.size());
}

namespace {

struct Axis {
  const char* name;
  double lo, hi, tick;
  double of(const sim::Viewpoint& v) const { return name[0] == 'd' ? v.d : name[0] == 'a' ? v.a : v.e; }
};

}  // namespace

cv::Mat camera_tracks_figure(const std::string& title, const std::vector<CameraTrack>& tracks) {
  const Axis d{"d (m)", 0, 10, 2}, a{"a (deg)", 0, 180, 30}, e{"e (deg)", -90, 0, 15};
  const std::pair<Axis, Axis> panels[] = {{d, a}, {a, e}, {d, e}};
  const int panel = 300, margin_left = 56, margin_top = 40, gap = 40, legend_h = 28;
  const int width = margin_left + 3 * (panel + gap), height = margin_top + panel + 44 + legend_h;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  std::vector<std::string> groups;
  for (const auto& t : tracks)
    if (std::find(groups.begin(), groups.end(), t.group) == groups.end()) groups.push_back(t.group);
  auto colour_of = [&](const std::string& g) { return palette(static_cast<int>(std::find(groups.begin(), groups.end(), g) - groups.begin())); };
  const sim::Viewpoint expert{};  // (3, 90, -45)
  for (int p = 0; p < 3; ++p) {
    const Axis& ax = panels[p].first;
    const Axis& ay = panels[p].second;
    const cv::Rect area(margin_left + p * (panel + gap), margin_top, panel, panel);
    auto px = [&](const sim::Viewpoint& v) {
      return cv::Point(static_cast<int>(std::lround(area.x + (ax.of(v) - ax.lo) / (ax.hi - ax.lo) * area.width)),
                       static_cast<int>(std::lround(area.y + area.height - (ay.of(v) - ay.lo) / (ay.hi - ay.lo) * area.height)));
    };
    for (double t = ax.lo; t <= ax.hi + 1e-9; t += ax.tick) {
      const int x = static_cast<int>(std::lround(area.x + (t - ax.lo) / (ax.hi - ax.lo) * area.width));
      cv::line(img, {x, area.y}, {x, area.y + area.height}, cv::Scalar(232, 232, 232));
      cv::putText(img, cv::format("%g", t), {x - 8, area.y + area.height + 15}, font, 0.38, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
    }
    for (double t = ay.lo; t <= ay.hi + 1e-9; t += ay.tick) {
      const int y = static_cast<int>(std::lround(area.y + area.height - (t - ay.lo) / (ay.hi - ay.lo) * area.height));
      cv::line(img, {area.x, y}, {area.x + area.width, y}, cv::Scalar(232, 232, 232));
      cv::putText(img, cv::format("%g", t), {area.x - 30, y + 4}, font, 0.38, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
    }
    cv::rectangle(img, area, cv::Scalar(80, 80, 80));
    cv::putText(img, ax.name, {area.x + area.width / 2 - 20, area.y + area.height + 32}, font, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, ay.name, {area.x - 30, area.y - 8}, font, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    for (const auto& t : tracks) {
      if (t.points.empty()) continue;
      const cv::Scalar c = colour_of(t.group);
      for (std::size_t i = 1; i < t.points.size(); ++i) cv::line(img, px(t.points[i - 1]), px(t.points[i]), c, 1, cv::LINE_AA);
      cv::circle(img, px(t.points.front()), 5, c, 1, cv::LINE_AA);
      cv::circle(img, px(t.points.back()), 3, c, cv::FILLED, cv::LINE_AA);
    }
    const cv::Point x = px(expert);
    cv::line(img, x + cv::Point(-7, -7), x + cv::Point(7, 7), cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
    cv::line(img, x + cv::Point(-7, 7), x + cv::Point(7, -7), cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
  }
  cv::putText(img, title, {margin_left, 22}, font, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  int lx = margin_left;
  const int ly = height - 12;
  for (const auto& g : groups) {
    cv::line(img, {lx, ly - 4}, {lx + 22, ly - 4}, colour_of(g), 2, cv::LINE_AA);
    cv::putText(img, g, {lx + 27, ly}, font, 0.42, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
    lx += 40 + 9 * static_cast<int>(g.size());
  }
  cv::putText(img, "x expert view, o start, . end", {std::max(lx + 10, width - 260), ly}, font, 0.42, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
  return img;
}

}  // namespace sb::bench
