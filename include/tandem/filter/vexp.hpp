#pragma once
/// @file
/// The vectorised exp of the moment-matching kernels, exported for tests and benchmarks.
///
/// Exact to double precision: within 1 ulp of the correctly rounded result for normal
/// results (measured by test/filter/test_vexp.cpp over [−746, 710]), results below
/// DBL_MIN rounded into the subnormal range, 0 below −745.2, +∞ above 709.8, NaN for NaN.
/// Uses AVX-512F/DQ or AVX2+FMA when libtandem was compiled for them, else std::exp.

namespace tandem::filter {

/// y[i] = exp(x[i]) for 0 ≤ i < n; x and y may be the same array. Allocation-free.
void vexp(const double* x, double* y, long n);

/// Instruction set the kernels were compiled for: "avx512", "avx2" or "scalar".
const char* simd_isa();

/// Doubles per SIMD register of that instruction set (8, 4 or 1).
int simd_width();

}  // namespace tandem::filter
