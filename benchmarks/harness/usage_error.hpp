#pragma once

#include <stdexcept>
#include <string>

namespace sb::bench {

// Bad input from the user (flag, value, file): reported as one line on stderr, exit code 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace sb::bench
