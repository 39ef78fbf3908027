// `sensorbench plot`: learning curves (eval.csv return_mean +- return_std) of one or more runs,
// or any column of another CSV in each directory (e.g. bench-train's losses.csv).
#include <cmath>
#include <memory>

#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/image_io.hpp"
#include "benchmarks/report/plot.hpp"

namespace sb::bench {

namespace {

struct PlotOptions {
  std::vector<std::string> runs, labels;
  std::string out, title = "learning curve", column = "return_mean", file = "eval.csv", x = "env_step", xlabel;
  double x_divide = 1.0;  // e.g. 3600: eval.csv's wall_s of a one-thread run in core-hours
  std::vector<double> hlines;
  std::vector<std::string> hline_labels;
};

void run_plot(const PlotOptions& o) {
  if (!o.labels.empty() && o.labels.size() != o.runs.size()) throw UsageError("--labels must name every --runs entry");
  if (!(o.x_divide > 0.0) || !std::isfinite(o.x_divide)) throw UsageError("--x-divide must be a positive number");
  check_writable(o.out);
  Plot plot;
  plot.title = o.title;
  plot.xlabel = !o.xlabel.empty() ? o.xlabel : o.x == "env_step" ? "env steps" : o.x;
  plot.ylabel = o.column;
  for (std::size_t k = 0; k < o.runs.size(); ++k) {
    const std::string file = (std::filesystem::path(o.runs[k]) / o.file).string();
    const auto rows = read_csv(file);
    if (rows.empty()) throw UsageError("'" + file + "' is empty");
    const auto& h = rows[0];
    const auto col = [&](const std::string& name) {
      const auto it = std::find(h.begin(), h.end(), name);
      if (it == h.end()) throw UsageError("'" + file + "' has no column '" + name + "'");
      return static_cast<std::size_t>(it - h.begin());
    };
    const std::size_t xi = col(o.x), yi = col(o.column);
    const bool band = o.column == "return_mean" && std::find(h.begin(), h.end(), "return_std") != h.end();
    const std::size_t si = band ? col("return_std") : 0;
    Series s;
    s.label = o.labels.empty() ? o.runs[k] : o.labels[k];
    for (std::size_t r = 1; r < rows.size(); ++r) {
      s.x.push_back(std::stod(rows[r][xi]) / o.x_divide);
      s.y.push_back(std::stod(rows[r][yi]));
      if (band) s.band.push_back(std::stod(rows[r][si]));
    }
    plot.series.push_back(std::move(s));
  }
  for (std::size_t i = 0; i < o.hlines.size(); ++i) {
    Series s;
    s.label = i < o.hline_labels.size() ? o.hline_labels[i] : "";
    double x0 = 0, x1 = 1;
    for (const auto& r : plot.series)
      if (!r.x.empty()) x0 = std::min(x0, r.x.front()), x1 = std::max(x1, r.x.back());
    s.x = {x0, x1};
    s.y = {o.hlines[i], o.hlines[i]};
    s.dashed = true;
    s.colour = cv::Scalar(90, 90, 90);
    plot.series.push_back(s);
  }
  write_image(o.out, plot.render());
}

}  // namespace

void add_plot_command(CLI::App& app) {
  auto o = std::make_shared<PlotOptions>();
  CLI::App* cmd = app.add_subcommand("plot", "Plot learning curves (eval.csv) of one or more run directories");
  cmd->add_option("--runs", o->runs, "run directories")->required();
  cmd->add_option("--labels", o->labels, "legend labels, one per run");
  cmd->add_option("--column", o->column, "column to plot")->capture_default_str();
  cmd->add_option("--file", o->file, "CSV file inside each run directory")->capture_default_str();
  cmd->add_option("--x", o->x, "column for the x axis")->capture_default_str();
  cmd->add_option("--x-divide", o->x_divide, "divide the x column by this (3600: wall_s in hours)")->capture_default_str();
  cmd->add_option("--xlabel", o->xlabel, "x axis label (default: the column's name)");
  cmd->add_option("--hline", o->hlines, "dashed reference line(s) at these values");
  cmd->add_option("--hline-label", o->hline_labels, "labels of the reference lines");
  cmd->add_option("--title", o->title, "plot title")->capture_default_str();
  cmd->add_option("--out", o->out, "output image (.png)")->required();
  cmd->callback([o] { run_plot(*o); });
}

}  // namespace sb::bench
