// Exported wrapper of the kernels' vectorised exp (contract: the header).
#include "tandem/filter/vexp.hpp"

#include "simd.hpp"

namespace tandem::filter {

void vexp(const double* x, double* y, long n) { simd::exp_array(x, y, n); }
const char* simd_isa() { return simd::kIsa; }
int simd_width() { return simd::kWidth; }

}  // namespace tandem::filter
