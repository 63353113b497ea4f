#pragma once
// Enum values and their names (the spelling of YAML keys, flags, JSON and the state store) in one
// table per enum, so the two directions cannot disagree:
//   inline constexpr EnumName<Mode> kModeNames[] = {{Mode::kA, "a"}, {Mode::kB, "b"}};
//   NameOf(kModeNames, Mode::kB) == "b";  ParseEnum(kModeNames, "c", "mode") is an error
//   "unknown mode 'c' (a or b)".

#include <cstddef>
#include <string>
#include <string_view>

#include "common/status.hpp"

namespace galimo {

template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

// The name of `value`; "?" for a value the table does not hold.
template <class E, std::size_t N>
constexpr std::string_view NameOf(const EnumName<E> (&table)[N], E value) {
  for (const EnumName<E>& entry : table) {
    if (entry.value == value) return entry.name;
  }
  return "?";
}

// "a", "a or b", "a, b or c".
template <class E, std::size_t N>
std::string ListNames(const EnumName<E> (&table)[N]) {
  std::string list;
  for (std::size_t i = 0; i < N; ++i) {
    if (i > 0) list += i + 1 == N ? " or " : ", ";
    list += table[i].name;
  }
  return list;
}

// The value named `text`, or "unknown <what> '<text>' (<the names>)".
template <class E, std::size_t N>
StatusOr<E> ParseEnum(const EnumName<E> (&table)[N], std::string_view text, std::string_view what) {
  for (const EnumName<E>& entry : table) {
    if (entry.name == text) return entry.value;
  }
  return Status::Error("unknown " + std::string(what) + " '" + std::string(text) + "' (" +
                       ListNames(table) + ")");
}

}  // namespace galimo
