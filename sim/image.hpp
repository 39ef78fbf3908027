#pragma once

#include <cstdint>
#include <vector>

namespace sb::sim {

// 8-bit RGB, row 0 at the top, rows packed (width * 3 bytes).
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
  bool operator==(const Image&) const = default;
  std::uint8_t at(int row, int col, int channel) const { return rgb[(static_cast<std::size_t>(row) * width + col) * 3 + channel]; }
};

}  // namespace sb::sim
