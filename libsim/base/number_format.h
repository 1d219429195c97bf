// seedsim::base number formatting: the one way library and program code turn
// a double into text (tables, reports, netlist commands, cache keys).
//
// FormatSignificant and FormatFixed give exactly what printf's "%.<n>g" and
// "%.<n>f" give in the "C" locale, whatever the process's locale is (they use
// std::to_chars, so no comma decimal separator can reach a CSV file or an
// ngspice command). Format is printf into a string of any length.
//
// Thread-safety: pure functions.
#pragma once

#include <string>

namespace seedsim::base {

// `value` with `digits` significant digits (1..17; 17 round-trips every
// double), as "%.<digits>g": "0.1", "1e-05", "1234.5", "nan", "-inf".
std::string FormatSignificant(double value, int digits = 17);

// `value` with `decimals` digits after the decimal point (0..40), as
// "%.<decimals>f": FormatFixed(2.345, 1) == "2.3".
std::string FormatFixed(double value, int decimals);

// printf-style formatting into a std::string; never truncates. Numbers follow
// the process's LC_NUMERIC like printf (seedsim never changes it from "C").
std::string Format(const char* format, ...) __attribute__((format(printf, 1, 2)));

}  // namespace seedsim::base
