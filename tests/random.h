#pragma once
/// The tests' random numbers: std::uniform_real_distribution and std::normal_distribution
/// over a std::mt19937, computed as libstdc++ computes them (std::generate_canonical's draws,
/// the polar method's pairs), so each seed gives the same numbers bit for bit, but without the
/// two long-double logarithms that libstdc++'s generate_canonical takes per number and that
/// clang does not fold: in the sanitizer build they were a third of test_robustness' time
/// (perf record, __ieee754_logl). With -ffp-contract=off (the project's flags) the arithmetic
/// below is the library's; the test_bvh case "random: ..." checks it against the library.
#include <cmath>
#include <random>
#include <type_traits>

namespace clrt::test {

/// std::generate_canonical<T, digits of T>(rng): one draw for float, two for double.
template <typename T>
T canonical(std::mt19937& rng) {
  static_assert(std::is_same<T, float>::value || std::is_same<T, double>::value, "float or double");
  T sum = T(rng());
  if (std::is_same<T, double>::value) sum += T(rng()) * T(4294967296.0);
  const T r = sum / (std::is_same<T, double>::value ? T(18446744073709551616.0) : T(4294967296.0));
  return r >= T(1) ? std::nextafter(T(1), T(0)) : r;
}

/// std::uniform_real_distribution<T>.
template <typename T>
class Uniform {
 public:
  explicit Uniform(T a = T(0), T b = T(1)) : a_(a), b_(b) {}
  T operator()(std::mt19937& rng) const { return canonical<T>(rng) * (b_ - a_) + a_; }

 private:
  T a_, b_;
};

/// std::normal_distribution<T>: pairs by the polar method, the second kept for the next call.
template <typename T>
class Normal {
 public:
  explicit Normal(T mean = T(0), T stddev = T(1)) : mean_(mean), stddev_(stddev) {}
  T operator()(std::mt19937& rng) {
    T r;
    if (saved_ok_) {
      saved_ok_ = false;
      r = saved_;
    } else {
      T x, y, r2;
      do {
        x = T(2.0) * canonical<T>(rng) - 1.0;
        y = T(2.0) * canonical<T>(rng) - 1.0;
        r2 = x * x + y * y;
      } while (r2 > 1.0 || r2 == 0.0);
      const T mult = std::sqrt(-2 * std::log(r2) / r2);
      saved_ = x * mult;
      saved_ok_ = true;
      r = y * mult;
    }
    return r * stddev_ + mean_;
  }

 private:
  T mean_, stddev_, saved_ = T(0);
  bool saved_ok_ = false;
};

}  // namespace clrt::test
