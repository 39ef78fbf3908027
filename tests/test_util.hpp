// Helpers shared by the harness test files: scratch directories and running the binary.
#pragma once

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "benchmarks/harness/usage_error.hpp"

namespace sb::test {

// An empty directory under /tmp, unique per test process.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("sb-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

// In a forked child: becomes build/sensorbench ARGS (exit 127 if that fails).
[[noreturn]] inline void exec_binary(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  std::string bin = SB_BINARY;
  argv.push_back(bin.data());
  std::vector<std::string> copy = args;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::execv(bin.c_str(), argv.data());
  ::_exit(127);
}

// Runs build/sensorbench ARGS; returns its exit code (or 0 at once with wait = false).
inline int run_binary(const std::vector<std::string>& args, pid_t* child = nullptr, bool wait = true) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    exec_binary(args);
  }
  if (child) *child = pid;
  if (!wait) return 0;
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Runs build/sensorbench ARGS with its stdout captured (stderr to /dev/null); returns the exit code.
inline int run_captured(const std::vector<std::string>& args, std::string* out) {
  std::string cmd = SB_BINARY;
  for (const auto& a : args) cmd += " '" + a + "'";
  cmd += " 2>/dev/null";
  FILE* p = ::popen(cmd.c_str(), "r");
  char buf[4096];
  out->clear();
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out->append(buf, n);
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Runs build/sensorbench ARGS with stderr captured into *err and, when fsize_limit > 0, a
// file-size limit of that many bytes (RLIMIT_FSIZE, as `ulimit -f`). Returns the exit code, or
// -N when signal N ended the process.
inline int run_binary_limited(const std::vector<std::string>& args, std::string* err, long fsize_limit = 0) {
  const std::filesystem::path err_file = std::filesystem::temp_directory_path() / ("sb-test-stderr-" + std::to_string(::getpid()));
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (fsize_limit > 0) {
      const rlimit lim{static_cast<rlim_t>(fsize_limit), static_cast<rlim_t>(fsize_limit)};
      ::setrlimit(RLIMIT_FSIZE, &lim);
    }
    const int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 2);
    const int null_fd = ::open("/dev/null", O_WRONLY);
    ::dup2(null_fd, 1);
    exec_binary(args);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (err) {
    std::ifstream in(err_file);
    std::stringstream ss;
    ss << in.rdbuf();
    *err = ss.str();
  }
  std::filesystem::remove(err_file);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

// base followed by extra: one command line and its variations.
inline std::vector<std::string> with_args(std::vector<std::string> base, const std::vector<std::string>& extra) {
  base.insert(base.end(), extra.begin(), extra.end());
  return base;
}

// A file's bytes.
inline std::string slurp(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The message of the UsageError that f throws, or "" when it throws none.
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const sb::bench::UsageError& e) {
    return e.what();
  }
  return "";
}

}  // namespace sb::test
