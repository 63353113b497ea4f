#pragma once
// Options structs described once. Each `XxxOptions` lists its fields in a table,
//   static constexpr auto Fields() { return std::tuple{options::Field{"name", &Xxx::name, range}, ...}; }
// (the way common/params/limo_params.hpp lists the five tuned parameters), and that one table
// drives:
//   - validation: options::Check reports every field outside its range in one style,
//     "<path>.<field>: must be in [lo, hi] (is v)", then the struct's own relations between
//     fields (an optional `void CheckRelations(options::Check&) const`);
//   - fingerprints: options::Fingerprint is "<path>.<field>=<exact value>;" over every field, so
//     a cache keyed by it can never outlive a change of any field;
//   - a compile-time check that the table names every member of the struct (a field added later
//     and forgotten in the table does not compile).
// Pure: values in, values out.

#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

namespace galimo::options {

// The valid values of a numeric field: an interval whose ends may be open or infinite.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  bool Contains(double v) const {
    if (std::isnan(v)) return false;
    const bool above = lo_open ? v > lo : v >= lo;
    const bool below = hi_open ? v < hi : v <= hi;
    return above && below;
  }
  // "must be >= 4", "must be > 0", "must be in [0, 1]", "must be in (0, 1)".
  std::string Describe() const;
};

inline constexpr Range kAny{};
constexpr Range AtLeast(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }
constexpr Range Above(double lo) { return {lo, std::numeric_limits<double>::infinity(), true, false}; }
constexpr Range Closed(double lo, double hi) { return {lo, hi, false, false}; }    // [lo, hi]
constexpr Range Open(double lo, double hi) { return {lo, hi, true, true}; }        // (lo, hi)
constexpr Range LeftOpen(double lo, double hi) { return {lo, hi, true, false}; }   // (lo, hi]
constexpr Range RightOpen(double lo, double hi) { return {lo, hi, false, true}; }  // [lo, hi)

// One field of an options struct: its name (also its YAML key), the member, its valid range
// (checked for arithmetic members; enums, strings and lists have their own relations).
template <class Owner, class T>
struct Field {
  std::string_view name;
  T Owner::*member;
  Range range = kAny;
};
template <class Owner, class T>
Field(std::string_view, T Owner::*, Range) -> Field<Owner, T>;
template <class Owner, class T>
Field(std::string_view, T Owner::*) -> Field<Owner, T>;

template <class O>
concept Described = requires { O::Fields(); };

namespace detail {

// Converts to anything: counts how many initialisers the aggregate O accepts, i.e. its members.
struct AnyValue {
  template <class T>
  operator T() const;  // never defined: only used in unevaluated contexts
};

template <class O, std::size_t... I>
constexpr bool AcceptsInitializers(std::index_sequence<I...>) {
  return requires { O{(void(I), AnyValue{})...}; };
}

template <class O, std::size_t N = 0>
constexpr std::size_t MemberCount() {
  if constexpr (AcceptsInitializers<O>(std::make_index_sequence<N + 1>{})) {
    return MemberCount<O, N + 1>();
  } else {
    return N;
  }
}

template <Described O>
constexpr void RequireCompleteTable() {
  static_assert(std::is_aggregate_v<O>, "an options struct is an aggregate with in-class defaults");
  static_assert(MemberCount<O>() == std::tuple_size_v<decltype(O::Fields())>,
                "the Fields() table of this options struct does not list every member");
}

std::string FormatNumber(double value);
void AppendValue(std::string* out, double value);
void AppendValue(std::string* out, std::int64_t value);
void AppendValue(std::string* out, std::uint64_t value);
void AppendValue(std::string* out, std::string_view value);

}  // namespace detail

// Calls visit(name, value, range) for every field of `options`, in table order (value is a
// reference to the member; const when `options` is const).
template <Described O, class Visit>
void ForEachField(O& options, Visit&& visit) {
  detail::RequireCompleteTable<std::remove_const_t<O>>();
  std::apply(
      [&](const auto&... field) { (visit(field.name, options.*(field.member), field.range), ...); },
      std::remove_const_t<O>::Fields());
}

// Collects the problems of one or more options structs, each "<path><field>: <why>".
class Check {
 public:
  Check() = default;

  // Records "<path><field>: <why>" unless `ok`.
  Check& Require(bool ok, std::string_view field, std::string_view why) {
    if (!ok) problems_->push_back(prefix_ + std::string(field) + ": " + std::string(why));
    return *this;
  }
  // A numeric value against its range ("must be in [lo, hi] (is v)").
  Check& InRange(std::string_view field, double value, const Range& range) {
    return Require(range.Contains(value), field,
                   range.Describe() + " (is " + detail::FormatNumber(value) + ")");
  }
  // Every field of `options` against its range, nested options structs under "<name>.", then
  // the struct's relations between fields.
  template <Described O>
  Check& Fields(const O& options) {
    ForEachField(options, [this](std::string_view name, const auto& value, const Range& range) {
      using T = std::remove_cvref_t<decltype(value)>;
      if constexpr (Described<T>) {
        Nested(name).Fields(value);
      } else if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
        InRange(name, static_cast<double>(value), range);
      }
    });
    if constexpr (requires { options.CheckRelations(*this); }) options.CheckRelations(*this);
    return *this;
  }
  // A check whose problems are prefixed with "<path><name>." and land in this one's list.
  Check Nested(std::string_view name) const {
    Check nested;
    nested.problems_ = problems_;
    nested.prefix_ = prefix_ + std::string(name) + ".";
    return nested;
  }

  bool ok() const { return problems_->empty(); }
  const std::vector<std::string>& problems() const { return *problems_; }
  // true when ok; otherwise false, with *why (when given) = the first problem.
  bool Result(std::string* why) const {
    if (!ok() && why != nullptr) *why = problems_->front();
    return ok();
  }

 private:
  // Shared with the checks made by Nested(), which add to the same list.
  std::shared_ptr<std::vector<std::string>> problems_ = std::make_shared<std::vector<std::string>>();
  std::string prefix_;
};

// The usual IsValid: every range and relation of `options`; *why names the first bad field.
template <Described O>
bool Validate(const O& options, std::string* why) {
  Check check;
  check.Fields(options);
  return check.Result(why);
}

namespace detail {

// The exact text of one value: integers in decimal, doubles in hexadecimal floating point,
// strings length-prefixed, lists item by item.
template <class T>
void AppendFieldValue(const T& value, std::string* out) {
  if constexpr (std::is_same_v<T, bool>) {
    AppendValue(out, std::int64_t{value});
  } else if constexpr (std::is_enum_v<T>) {
    AppendValue(out, static_cast<std::int64_t>(value));
  } else if constexpr (std::is_floating_point_v<T>) {
    AppendValue(out, static_cast<double>(value));
  } else if constexpr (std::is_unsigned_v<T>) {
    AppendValue(out, static_cast<std::uint64_t>(value));
  } else if constexpr (std::is_integral_v<T>) {
    AppendValue(out, static_cast<std::int64_t>(value));
  } else if constexpr (std::is_convertible_v<const T&, std::string_view>) {
    AppendValue(out, std::string_view(value));
  } else {  // a list
    for (const auto& item : value) {
      AppendFieldValue(item, out);
      *out += ',';
    }
  }
}

}  // namespace detail

// "<path>.<field>=<exact value>;" over every field (doubles in hexadecimal floating point,
// strings length-prefixed): equal fingerprints <=> equal options.
template <Described O>
void AppendFingerprint(const O& options, std::string* out, const std::string& path = "") {
  ForEachField(options, [&](std::string_view name, const auto& value, const Range&) {
    using T = std::remove_cvref_t<decltype(value)>;
    const std::string key = path + std::string(name);
    if constexpr (Described<T>) {
      AppendFingerprint(value, out, key + ".");
    } else {
      *out += key;
      *out += '=';
      detail::AppendFieldValue(value, out);
      *out += ';';
    }
  });
}

template <Described O>
std::string Fingerprint(const O& options) {
  std::string out;
  AppendFingerprint(options, &out);
  return out;
}

}  // namespace galimo::options
