// Element-wise atan2 and asin over arrays, many at once: the coach's feedback evaluates millions
// of them (docs/coach.md, "Speed"). With GCC these are glibc's vector functions (libmvec, 4 lanes
// where the processor has AVX2, else 2), within 4 ulp of the scalar ones and about seven times
// faster; other compilers call the scalar functions. Inputs must be finite.
#pragma once

#include <cstddef>

namespace emotion {

// out[i] = atan2(y[i], x[i]) for i < n. out may not overlap y or x.
void Atan2Many(const double* y, const double* x, double* out, std::size_t n);

// out[i] = asin(x[i]) for i < n, x[i] in [-1, 1]. out may not overlap x.
void AsinMany(const double* x, double* out, std::size_t n);

}  // namespace emotion
