#pragma once
// Grid cells and headings (model.md §2). Plain value types shared by every layer.
#include <array>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <string>

namespace mrtb {

struct Cell {
  int x = 0;
  int y = 0;
  constexpr bool operator==(const Cell& o) const { return x == o.x && y == o.y; }
  constexpr bool operator!=(const Cell& o) const { return !(*this == o); }
  // "Lower cell": lexicographic on (x, y).
  constexpr bool operator<(const Cell& o) const { return x != o.x ? x < o.x : y < o.y; }
};

inline int manhattan(Cell a, Cell b) { return std::abs(a.x - b.x) + std::abs(a.y - b.y); }

// Headings / unit moves in the fixed order N, E, S, W (index 0..3).
inline constexpr std::array<Cell, 4> kDirs{{{0, 1}, {1, 0}, {0, -1}, {-1, 0}}};
inline int dir_index(Cell d) {
  for (int i = 0; i < 4; ++i)
    if (kDirs[i] == d) return i;
  return -1;
}

// Largest grid side the testbed accepts (mission.grid_size, generated scenario sets): G * G and every
// dense index below stay far inside int, and a trial's memory stays bounded (docs/configuration.md).
inline constexpr int kMaxGridSide = 1000;
static_assert(int64_t(kMaxGridSide) * kMaxGridSide * 4 < int64_t(INT32_MAX), "dense grid indices must fit in int");

// Dense index of a cell on a G x G grid (x-major; only used for storage, never for ordering).
// Valid for 1 <= side <= kMaxGridSide (WorldTruth and the config loader refuse other sides).
struct Grid {
  int side = 19;
  bool in_bounds(Cell c) const { return c.x >= 0 && c.y >= 0 && c.x < side && c.y < side; }
  int index(Cell c) const { return c.x * side + c.y; }
  Cell cell(int idx) const { return Cell{idx / side, idx % side}; }
  int cells() const { return side * side; }
};

std::string to_string(Cell c);  // "(x,y)"

// Robot ids are ints 0..N-1; their text form is zero-padded to two digits ("00").
std::string robot_name(int rid);

}  // namespace mrtb

template <>
struct std::hash<mrtb::Cell> {
  size_t operator()(const mrtb::Cell& c) const noexcept {
    return std::hash<int64_t>()((int64_t(c.x) << 32) ^ uint32_t(c.y));
  }
};
