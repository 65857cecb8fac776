// Compiled with -ffast-math (common/CMakeLists.txt), which is what lets GCC call libmvec's
// vector variants from these loops; nothing else belongs in this file, so that no other code
// runs under fast-math's assumptions.
#include "vector_math.h"

#include <cmath>

namespace emotion {

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void Atan2Many(const double* __restrict y, const double* __restrict x, double* __restrict out,
               std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = std::atan2(y[i], x[i]);
}

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void AsinMany(const double* __restrict x, double* __restrict out, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = std::asin(x[i]);
}

}  // namespace emotion
