// A branch-free test for NaN and Inf that vectorises at the baseline x86-64 target (std::isfinite
// does not, and cost 4% of a run as a separate scan of the state).
#pragma once
#include <cstdint>
#include <cstring>

namespace pdlab {

// 0x80000000 when x is NaN or +-Inf, else 0. Non-finite <=> all eleven exponent bits set: on the
// high 32-bit word, (hi & 0x7ff00000) + 0x00100000 carries into bit 31 exactly then. OR the
// results of many values and test once.
inline uint32_t nonfinite_bit(double x) {
  uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return ((static_cast<uint32_t>(b >> 32) & 0x7ff00000u) + 0x00100000u) & 0x80000000u;
}

}  // namespace pdlab
