#pragma once
/// Number formatting for printed figures.
#include <string>

namespace clrt {

/// x with `digits` significant digits in fixed notation, without an exponent: 14.48 -> "14.5",
/// 5.812 -> "5.81", 0.003312 -> "0.00331", 1234.6 -> "1235" (whole numbers keep every digit).
/// Zero is "0"; infinities and NaN print as "inf", "-inf", "nan".
std::string format_significant(double x, int digits = 3);

}  // namespace clrt
