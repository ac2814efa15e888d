// Race-free scatter for half-list loops under OpenMP: thread 0 writes into the output array itself,
// every other thread into a private copy, and the copies are folded in afterwards. Memory is
// (threads - 1) x n x width doubles; with one thread there is no copy at all.
#pragma once
#include <algorithm>
#include <vector>

#include <omp.h>

namespace sphdem {

class ScatterBuffers {
 public:
  // `out` must already hold the values thread 0 starts from; private copies start at `fill`.
  void prepare(double* out, std::size_t size, double fill) {
    out_ = out;
    size_ = size;
    threads_ = omp_get_max_threads();
    buffers_.resize(threads_ > 1 ? (threads_ - 1) * size : 0);
    std::fill(buffers_.begin(), buffers_.end(), fill);
  }
  double* target(int thread) { return thread == 0 ? out_ : buffers_.data() + (thread - 1) * size_; }

  void reduce_sum() {
    for (int t = 1; t < threads_; ++t) {
      const double* b = target(t);
#pragma omp parallel for schedule(static)
      for (std::size_t i = 0; i < size_; ++i) out_[i] += b[i];
    }
  }
  void reduce_max() {
    for (int t = 1; t < threads_; ++t) {
      const double* b = target(t);
#pragma omp parallel for schedule(static)
      for (std::size_t i = 0; i < size_; ++i) out_[i] = std::max(out_[i], b[i]);
    }
  }

 private:
  double* out_ = nullptr;
  std::size_t size_ = 0;
  int threads_ = 1;
  std::vector<double> buffers_;
};

}  // namespace sphdem
