#include "benchmarks/harness/csv.hpp"

#include <charconv>
#include <cmath>
#include <sstream>

#include "benchmarks/harness/usage_error.hpp"

namespace sb::bench {

namespace fs = std::filesystem;

std::string fmt(double value) {
  if (std::isnan(value)) return "nan";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, value);
  return std::string(buf, res.ptr);
}

std::vector<std::vector<std::string>> read_csv(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw UsageError("cannot read '" + file.string() + "'");
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) fields.push_back(f);
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    rows.push_back(std::move(fields));
  }
  return rows;
}

void CsvWriter::open(const fs::path& file, const std::vector<std::string>& header, long keep_rows) {
  header_ = header;
  file_ = file;
  rows_ = 0;
  if (fs::exists(file)) {
    // Keep the header and the first keep_rows rows; rewrite through a temp file.
    std::ifstream in(file);
    std::string line, kept;
    long n = -1;
    while (std::getline(in, line) && n < keep_rows) {
      if (n < 0 && !line.empty()) {
        std::vector<std::string> h;
        std::stringstream ss(line);
        std::string f;
        while (std::getline(ss, f, ',')) h.push_back(f);
        header_ = h;
      }
      kept += line + "\n";
      ++n;
    }
    rows_ = std::max(0L, n);
    const fs::path tmp = file.string() + ".tmp";
    {
      std::ofstream out(tmp, std::ios::trunc);
      out << kept;
      out.close();
      if (!out) throw UsageError("cannot rewrite '" + file.string() + "' (disk full or file too large?)");
    }
    fs::rename(tmp, file);
    out_.open(file, std::ios::app);
    if (kept.empty() && !header_.empty()) row(header_), rows_ = 0;
  } else {
    out_.open(file, std::ios::app);
    if (!out_) throw UsageError("cannot write '" + file.string() + "'");
    if (!header_.empty()) {
      row(header_);
      rows_ = 0;
    }
  }
  if (!out_) throw UsageError("cannot write '" + file.string() + "'");
}

void CsvWriter::row(const std::vector<std::string>& values) {
  for (std::size_t i = 0; i < values.size(); ++i) out_ << (i ? "," : "") << values[i];
  out_ << "\n";
  out_.flush();
  if (!out_) throw UsageError("cannot append to '" + file_.string() + "' (disk full or file too large?)");
  ++rows_;
}

}  // namespace sb::bench
