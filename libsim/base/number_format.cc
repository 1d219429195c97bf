#include "base/number_format.h"

#include <charconv>
#include <cstdarg>
#include <cstdio>
#include <stdexcept>
#include <system_error>

namespace seedsim::base {

namespace {

std::string ToChars(double value, std::chars_format fmt, int precision) {
  // %.40f of 1e308 has 309 + 1 + 40 digits; %.17g at most 24 characters.
  char buf[400];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, value, fmt, precision);
  if (ec != std::errc()) throw std::length_error("number too long to format");
  return std::string(buf, end);
}

}  // namespace

std::string FormatSignificant(double value, int digits) {
  if (digits < 1 || digits > 17) throw std::invalid_argument("FormatSignificant: digits must be in 1..17");
  return ToChars(value, std::chars_format::general, digits);
}

std::string FormatFixed(double value, int decimals) {
  if (decimals < 0 || decimals > 40) throw std::invalid_argument("FormatFixed: decimals must be in 0..40");
  return ToChars(value, std::chars_format::fixed, decimals);
}

std::string Format(const char* format, ...) {
  va_list args;
  va_start(args, format);
  va_list again;
  va_copy(again, args);
  const int n = std::vsnprintf(nullptr, 0, format, args);
  va_end(args);
  std::string out;
  if (n > 0) {
    out.resize(std::size_t(n) + 1);
    std::vsnprintf(out.data(), out.size(), format, again);
    out.resize(std::size_t(n));
  }
  va_end(again);
  return out;
}

}  // namespace seedsim::base
