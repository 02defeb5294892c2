#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdlib>

int main(int argc, char** argv) {
  // Mesa's rusticl lists its CPU device (llvmpipe) only when asked to; the device suites run
  // on every OpenCL implementation installed, so the tests ask, before anything in the
  // process lists the platforms (the child clrt processes inherit it). A value the caller set
  // is kept.
  setenv("RUSTICL_ENABLE", "llvmpipe", 0);
  doctest::Context context(argc, argv);
  return context.run();
}
