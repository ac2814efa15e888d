// A minimal check macro for the C++ unit tests: counts passes and failures and prints each failure
// with its location; main() ends with report(), whose "N passed, N failed" line CI can read.
#pragma once
#include <cstdio>

namespace sphdem_test {
inline int failures = 0, passes = 0;
inline int report() {
  std::printf("%d passed, %d failed\n", passes, failures);
  return failures ? 1 : 0;
}
}  // namespace sphdem_test

#define CHECK(cond, ...)                                 \
  do {                                                   \
    if (cond) {                                          \
      ++sphdem_test::passes;                             \
    } else {                                             \
      ++sphdem_test::failures;                           \
      std::printf("FAIL %s:%d: ", __FILE__, __LINE__);   \
      std::printf(__VA_ARGS__);                          \
      std::printf("\n");                                 \
    }                                                    \
  } while (0)
