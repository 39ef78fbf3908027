// The benchmark matrix: env x method x view x seed cells, each one run directory
// <runs>/<name>/<env>/<method>/<view>/seed<k>. Cells are numbered in a fixed order so that an
// external executor (Slurm, see cmd_slurm.cpp) can run cell K with `matrix ... --cell K`.
// A matrix may also have variants (the ablation: labelled sets of --set lines on the same
// method); its cells then live in <runs>/<name>/<env>/<method>/<variant dir>/<view>/seed<k>.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace sb::bench {

struct MatrixSpec {
  std::string preset = "small";
  std::string name;                    // default: the preset's name
  std::filesystem::path runs = "runs";
  std::vector<std::string> envs;       // empty: the preset's (matrix.envs) or both
  std::vector<std::string> methods;    // empty: the preset's or the seven of the paper
  std::vector<std::string> views;      // set names (paper, hard, consistency) or specs; empty: preset's
  int seeds = 0;                       // 0: the preset's
  std::vector<std::string> sets;       // --set lines for every cell
  // Variants, each "LABEL" or "LABEL|key=value|key=value" (e.g. "w/o SA|agent.separate_actors=false").
  // Empty: the plain matrix, one cell per env x method x view x seed.
  std::vector<std::string> variants;
};

struct Variant {
  std::string label;              // as in the paper's tables: "w/o SA", "DE-(5,1)", "eps0=0.01"
  std::vector<std::string> sets;  // its --set lines, applied after the matrix's own
  std::string dir;                // directory name: the label made path-safe ("wo-SA", "DE-5-1")
};
// Parses "LABEL|set|set"; throws UsageError for an empty label or a malformed set line.
Variant parse_variant(const std::string& text);
std::string format_variant(const Variant& v);
// "w/o R&SA" -> "wo-R-SA", "DE-(10,5)" -> "DE-10-5", "eps0=0.01" -> "eps0-0.01".
std::string variant_dir_name(const std::string& label);

struct Cell {
  int index = 0;
  std::string env, method, view;  // view in canonical form ("d5a60e-20")
  int seed = 0;
  std::filesystem::path dir;
  int variant = -1;  // index into the spec's variants; -1: no variants
};

enum class CellState { kTodo, kPartial, kRunning, kDone, kFailed };
const char* to_string(CellState s);

// The seven methods of the paper's comparison, in table order.
const std::vector<std::string>& paper_methods();
// "paper" (the seven named views), "hard" (the four hard views), "consistency" (Expert, Easy,
// Medium, Hard) or a single spec; throws UsageError for anything else.
std::vector<std::string> expand_view_set(const std::string& name_or_spec);

// Fills the preset's defaults into `spec` and validates every name (UsageError on bad input).
MatrixSpec complete_spec(MatrixSpec spec);
std::vector<Cell> expand_cells(const MatrixSpec& complete);

// From the cell's files: done = finished at the configured budget; running = claimed by a live
// process; failed = the last attempt raised an error; partial = has checkpoints.
CellState cell_state(const MatrixSpec& complete, const Cell& cell);

// The arguments that select this matrix (for re-running cells in child processes or on a
// cluster): "--preset P --name N --runs DIR --envs ... --methods ... --views ... --seeds S".
std::vector<std::string> matrix_args(const MatrixSpec& complete);

// The variant of a cell (an empty label and no sets in a matrix without variants).
Variant cell_variant(const MatrixSpec& complete, const Cell& cell);
// The cell's resolved config (the matrix's --set lines, then its variant's).
nlohmann::json cell_config(const MatrixSpec& complete, const Cell& cell, int threads);

// Runs one cell in this process under its claim (flock on <dir>.claim). A variant cell also gets
// <dir>/variant.json ({"label", "sets", "order"}), which the ablation report reads. Returns 0 when the
// cell is done, 1 when training failed (status.json says why), 3 when another process holds
// the claim. Throws UsageError for bad input.
int run_cell(const MatrixSpec& complete, const Cell& cell, int threads, bool quiet);

}  // namespace sb::bench
