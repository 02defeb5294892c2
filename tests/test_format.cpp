// Printed figures: significant digits on slow and fast devices alike.
#include <doctest/doctest.h>

#include <cmath>

#include "core/format.h"

using namespace clrt;

TEST_CASE("format_significant keeps three significant digits at every scale") {
  struct Case {
    double x;
    const char* text;
  };
  for (Case c : {Case{0.0033, "0.00330"},
                 {0.003312, "0.00331"},
                 {5.812, "5.81"},
                 {14.48, "14.5"},
                 {123.4, "123"},
                 {1234.6, "1235"},
                 {9.996, "10.0"},
                 {0.09996, "0.100"},
                 {1.0, "1.00"},
                 {-2.346, "-2.35"},
                 {0.0, "0"},
                 {1e-9, "0.00000000100"},
                 {INFINITY, "inf"},
                 {-INFINITY, "-inf"},
                 {NAN, "nan"}})
    CHECK_MESSAGE(format_significant(c.x) == c.text, c.x << " printed as " << format_significant(c.x));
  CHECK(format_significant(14.48, 2) == "14");
  CHECK(format_significant(0.0033, 1) == "0.003");
}
