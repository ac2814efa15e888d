// One neighbour-list entry's kernel, evaluated the way both density passes (summation, continuity) do it
// and cached for the passes that follow at the same positions (forces, shifting, implicit viscosity):
// F = (dW/dr)/r into grad[k] and, with StoreValue, W into value[k]; zeros outside the 2h support, where
// the entry is in the list only because of the skin.
#pragma once
#include <cmath>
#include <cstdint>

#include "sphdem/cubic_spline_kernel.hpp"

namespace sphdem {

// Returns false outside the support (W and F are then not set).
template <bool StoreValue>
inline bool cache_pair_kernel(const CubicSplineKernel& kernel, double r2, double support2, double* grad,
                              double* value, std::int64_t k, double& W, double& F) {
  if (r2 >= support2) {
    grad[k] = 0.0;
    if constexpr (StoreValue) value[k] = 0.0;
    return false;
  }
  kernel.value_and_derivative_over_r(std::sqrt(r2), W, F);
  grad[k] = F;
  if constexpr (StoreValue) value[k] = W;
  return true;
}

}  // namespace sphdem
