#include "benchmarks/scale/tune.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <nlopt.hpp>

#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/csv.hpp"

namespace sb::bench {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// "agent.scale" -> the value in the resolved config, or null when there is none.
const json* config_value(const json& resolved, const std::string& key) {
  const json* node = &resolved;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty() || !node->is_object() || !node->contains(part)) return nullptr;
    node = &(*node)[part];
    if (dot == std::string::npos) return node;
    start = dot + 1;
  }
}

double number(const std::string& text, const std::string& what) {
  std::size_t used = 0;
  double v = NAN;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v)) throw UsageError("bad bound '" + text + "' in " + what + " (want a number)");
  return v;
}

double clamp_into(double v, double lo, double hi, bool ok) { return ok && v >= lo && v <= hi ? v : 0.5 * (lo + hi); }

}  // namespace

std::vector<TuneParam> parse_tune_params(const std::string& list, const json& resolved) {
  std::vector<TuneParam> params;
  const std::string usage = " (want eps0[=LO:HI], ensemble[=N1LO:N1HI] or agent.KEY=LO:HI[:log], comma-separated)";
  for (const std::string& item : split(list, ',')) {
    if (item.empty()) throw UsageError("empty entry in --params '" + list + "'" + usage);
    const std::size_t eq = item.find('=');
    TuneParam p;
    p.name = item.substr(0, eq);
    std::vector<std::string> bounds;
    if (eq != std::string::npos) bounds = split(item.substr(eq + 1), ':');
    const std::string what = "--params entry '" + item + "'";
    std::string key;
    if (p.name == "eps0") {
      p.kind = TuneParam::Kind::kEps0, key = "agent.eps0", p.lo = 0.01, p.hi = 2, p.log_scale = true;
    } else if (p.name == "ensemble") {
      p.kind = TuneParam::Kind::kEnsemble, key = "agent.ensemble", p.lo = 1, p.hi = 10, p.integer = true;
    } else if (p.name.rfind("agent.", 0) == 0 || p.name.rfind("run.", 0) == 0 || p.name.rfind("sim.", 0) == 0) {
      p.kind = TuneParam::Kind::kKey, key = p.name;
      if (bounds.empty()) throw UsageError(what + " needs bounds: " + p.name + "=LO:HI[:log]");
    } else {
      throw UsageError("unknown tuning parameter '" + p.name + "'" + usage);
    }
    for (const auto& q : params)
      if (q.name == p.name) throw UsageError("--params names '" + p.name + "' twice");
    const json* current = config_value(resolved, key);
    if (!current) throw UsageError("--params '" + p.name + "' sets '" + key + "', which method '" + resolved.value("method", "?") + "' does not have");
    if (p.kind == TuneParam::Kind::kEnsemble ? !current->is_array() : !current->is_number())
      throw UsageError("--params '" + p.name + "': config key '" + key + "' is not " + (p.kind == TuneParam::Kind::kEnsemble ? "a list" : "a number"));
    if (p.kind == TuneParam::Kind::kKey) p.integer = current->is_number_integer();
    if (!bounds.empty()) {
      const bool log_suffix = bounds.size() == 3 && bounds[2] == "log";
      if (bounds.size() != 2 && !(bounds.size() == 3 && p.kind == TuneParam::Kind::kKey && log_suffix))
        throw UsageError("bad bounds in " + what + usage);
      p.lo = number(bounds[0], what), p.hi = number(bounds[1], what);
      if (log_suffix) p.log_scale = true;
    }
    if (!(p.lo < p.hi)) throw UsageError("bad bounds in " + what + ": the lower bound must be below the upper");
    if (p.log_scale && p.lo <= 0) throw UsageError("bad bounds in " + what + ": a log-scale range must be positive");
    if (p.kind == TuneParam::Kind::kEnsemble && (p.lo < 1 || p.hi > 100 || p.lo != std::floor(p.lo) || p.hi != std::floor(p.hi)))
      throw UsageError("bad bounds in " + what + ": N1 takes whole numbers in [1, 100]");
    params.push_back(p);
  }
  return params;
}

TuneBox tune_box(const std::vector<TuneParam>& params, const json& resolved) {
  TuneBox box;
  for (const auto& p : params) {
    const std::string key = p.kind == TuneParam::Kind::kEps0 ? "agent.eps0" : p.kind == TuneParam::Kind::kEnsemble ? "agent.ensemble" : p.name;
    const json& current = *config_value(resolved, key);
    if (p.kind == TuneParam::Kind::kEnsemble) {
      box.lower.insert(box.lower.end(), {p.lo, 0.0});
      box.upper.insert(box.upper.end(), {p.hi, 1.0});
      const bool pair = current.size() == 2 && current[0].is_number() && current[1].is_number();
      const double n1 = pair ? current[0].get<double>() : NAN, n2 = pair ? current[1].get<double>() : NAN;
      box.start.push_back(clamp_into(n1, p.lo, p.hi, pair));
      box.start.push_back(pair && n1 > 1 ? std::clamp((n2 - 1) / (n1 - 1), 0.0, 1.0) : 0.5);
      continue;
    }
    const double lo = p.log_scale ? std::log10(p.lo) : p.lo, hi = p.log_scale ? std::log10(p.hi) : p.hi;
    const double v = current.get<double>();
    box.lower.push_back(lo);
    box.upper.push_back(hi);
    box.start.push_back(p.log_scale ? clamp_into(v > 0 ? std::log10(v) : NAN, lo, hi, v > 0) : clamp_into(v, lo, hi, true));
  }
  return box;
}

std::pair<int, int> ensemble_sizes(double x1, double x2) {
  const int n1 = std::max(1, static_cast<int>(std::lround(x1)));
  const int n2 = 1 + static_cast<int>(std::lround(std::clamp(x2, 0.0, 1.0) * (n1 - 1)));
  return {n1, n2};
}

std::vector<std::pair<std::string, double>> tune_values(const std::vector<TuneParam>& params, const std::vector<double>& x) {
  std::vector<std::pair<std::string, double>> out;
  std::size_t i = 0;
  for (const auto& p : params) {
    if (p.kind == TuneParam::Kind::kEnsemble) {
      const auto [n1, n2] = ensemble_sizes(x.at(i), x.at(i + 1));
      out.push_back({"N1", n1});
      out.push_back({"N2", n2});
    } else {
      double v = p.log_scale ? std::pow(10.0, x.at(i)) : x.at(i);
      // Four significant digits: readable --set lines, and nearby points share a cached trial.
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.4g", v);
      v = p.integer ? static_cast<double>(std::lround(v)) : std::stod(buf);
      out.push_back({p.name, v});
    }
    i += p.dims();
  }
  return out;
}

std::vector<std::string> tune_sets(const std::vector<TuneParam>& params, const std::vector<double>& x) {
  std::vector<std::string> sets;
  const auto values = tune_values(params, x);
  std::size_t k = 0;
  for (const auto& p : params) {
    if (p.kind == TuneParam::Kind::kEnsemble) {
      sets.push_back("agent.ensemble=[" + std::to_string(static_cast<int>(values[k].second)) + "," +
                     std::to_string(static_cast<int>(values[k + 1].second)) + "]");
      k += 2;
      continue;
    }
    const std::string key = p.kind == TuneParam::Kind::kEps0 ? "agent.eps0" : p.name;
    const double v = values[k++].second;
    sets.push_back(key + "=" + (p.integer ? std::to_string(static_cast<long long>(v)) : fmt(v)));
  }
  return sets;
}

namespace {

// NLopt's derivative-free algorithms with box bounds (gradient-based ones need derivatives of
// the return, which a training run does not have).
const std::vector<std::string> kAlgorithms = {"LN_SBPLX",  "LN_BOBYQA",  "LN_COBYLA",    "LN_NELDERMEAD", "LN_NEWUOA_BOUND", "LN_PRAXIS",
                                              "GN_DIRECT", "GN_DIRECT_L", "GN_DIRECT_L_RAND", "GN_CRS2_LM",   "GN_ISRES",        "GN_ESCH"};

}  // namespace

const std::vector<std::string>& tune_algorithms() { return kAlgorithms; }

void check_tune_algorithm(const std::string& name) {
  if (std::find(kAlgorithms.begin(), kAlgorithms.end(), name) != kAlgorithms.end()) return;
  std::string known;
  for (const auto& a : kAlgorithms) known += (known.empty() ? "" : ", ") + a;
  throw UsageError("unknown --algo '" + name + "' (known: " + known + ")");
}

std::string trial_name(const json& resolved) {
  json c = resolved;
  if (c.contains("run")) c["run"].erase("threads");
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const unsigned char ch : c.dump()) h = (h ^ ch) * 0x100000001b3ull;
  char buf[32];
  std::snprintf(buf, sizeof buf, "trial-%016llx", static_cast<unsigned long long>(h));
  return buf;
}

double tune_objective(const fs::path& run_dir) {
  const auto rows = read_csv(run_dir / "eval.csv");
  if (rows.size() < 2) return NAN;
  const auto& header = rows[0];
  const auto col = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw UsageError("'" + (run_dir / "eval.csv").string() + "' has no column '" + name + "'");
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t step = col("env_step"), ret = col("return_mean");
  std::vector<double> after_start;
  for (std::size_t r = 1; r < rows.size(); ++r)
    if (rows[r].size() > std::max(step, ret) && std::stol(rows[r][step]) > 0) after_start.push_back(std::stod(rows[r][ret]));
  if (after_start.empty()) return std::stod(rows[1].at(ret));
  const std::size_t n = std::min<std::size_t>(2, after_start.size());
  double sum = 0;
  for (std::size_t i = after_start.size() - n; i < after_start.size(); ++i) sum += after_start[i];
  return sum / static_cast<double>(n);
}

std::string nlopt_maximise(const std::string& algorithm, const TuneBox& box, int budget, unsigned long seed,
                           const std::function<double(const std::vector<double>&)>& objective, std::vector<double>& best_x, double& best_f) {
  check_tune_algorithm(algorithm);
  const auto n = static_cast<unsigned>(box.start.size());
  nlopt::opt opt(static_cast<nlopt::algorithm>(nlopt_algorithm_from_string(algorithm.c_str())), n);
  nlopt::srand(seed);  // the stochastic ones (CRS2, ISRES, ESCH, PRAXIS, DIRECT_L_RAND)
  opt.set_lower_bounds(box.lower);
  opt.set_upper_bounds(box.upper);
  opt.set_maxeval(budget);
  std::vector<double> step(n);
  for (unsigned i = 0; i < n; ++i) step[i] = 0.25 * (box.upper[i] - box.lower[i]);
  opt.set_initial_step(step);
  // NLopt swallows exceptions from the objective; keep the first and rethrow it afterwards.
  struct Context {
    const std::function<double(const std::vector<double>&)>* f;
    std::exception_ptr error;
  } ctx{&objective, nullptr};
  opt.set_max_objective(
      [](const std::vector<double>& x, std::vector<double>&, void* data) {
        auto* c = static_cast<Context*>(data);
        try {
          return (*c->f)(x);
        } catch (...) {
          c->error = std::current_exception();
          throw nlopt::forced_stop();
        }
      },
      &ctx);
  best_x = box.start;
  std::string reason;
  try {
    reason = nlopt_result_to_string(static_cast<nlopt_result>(opt.optimize(best_x, best_f)));
  } catch (const nlopt::roundoff_limited&) {
    reason = "ROUNDOFF_LIMITED";
  } catch (const nlopt::forced_stop&) {
    reason = "FORCED_STOP";
  } catch (const std::invalid_argument& e) {
    if (ctx.error) std::rethrow_exception(ctx.error);
    throw UsageError("NLopt refused " + algorithm + " on this search space (" + std::to_string(n) + " dimension(s)): " + e.what());
  } catch (const std::runtime_error& e) {
    if (ctx.error) std::rethrow_exception(ctx.error);
    reason = std::string("FAILURE (") + e.what() + ")";
  }
  if (ctx.error) std::rethrow_exception(ctx.error);
  return reason;
}

}  // namespace sb::bench
