// Append-only CSV files, flushed per row, that can be cut back to a checkpoint's row count.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace sb::bench {

class CsvWriter {
 public:
  CsvWriter() = default;
  // Opens `file` for appending. An existing file keeps its header and its first `keep_rows`
  // data rows (rows written after the checkpoint being resumed are dropped); a new file, or
  // keep_rows < 0 with no file, gets `header`.
  void open(const std::filesystem::path& file, const std::vector<std::string>& header, long keep_rows = 0);
  bool is_open() const { return out_.is_open(); }
  void row(const std::vector<std::string>& values);
  long rows() const { return rows_; }
  const std::vector<std::string>& header() const { return header_; }

 private:
  std::ofstream out_;
  std::filesystem::path file_;
  std::vector<std::string> header_;
  long rows_ = 0;
};

std::string fmt(double value);  // shortest round-trip text of a double ("nan" for NaN)

// Reads a CSV into rows of fields (no quoting: the suite never writes commas in fields).
std::vector<std::vector<std::string>> read_csv(const std::filesystem::path& file);

}  // namespace sb::bench
