#include "common/options.hpp"

namespace galimo::options {

std::string Range::Describe() const {
  const bool has_lo = std::isfinite(lo);
  const bool has_hi = std::isfinite(hi);
  const std::string l = detail::FormatNumber(lo), h = detail::FormatNumber(hi);
  if (has_lo && has_hi) {
    return "must be in " + std::string(lo_open ? "(" : "[") + l + ", " + h + (hi_open ? ")" : "]");
  }
  if (has_lo) return std::string("must be ") + (lo_open ? "> " : ">= ") + l;
  if (has_hi) return std::string("must be ") + (hi_open ? "< " : "<= ") + h;
  return "must be a number";
}

namespace detail {

std::string FormatNumber(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.10g", value);
  return text;
}

void AppendValue(std::string* out, double value) {
  char text[40];
  std::snprintf(text, sizeof text, "%a", value);  // exact
  *out += text;
}

void AppendValue(std::string* out, std::int64_t value) { *out += std::to_string(value); }
void AppendValue(std::string* out, std::uint64_t value) { *out += std::to_string(value); }

void AppendValue(std::string* out, std::string_view value) {
  *out += std::to_string(value.size());
  *out += ':';
  *out += value;
}

}  // namespace detail
}  // namespace galimo::options
