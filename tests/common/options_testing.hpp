#pragma once
// Test helper: perturbs every leaf field of a described options struct (common/options.hpp) in
// turn, so a test can assert that each one changes a fingerprint or is caught by validation.

#include <functional>
#include <string>
#include <type_traits>

#include "common/options.hpp"

namespace galimo::testing {

// Calls `visit(path, perturbed)` once per leaf field of O: `perturbed` is `base` with only that
// field changed (numbers +1 or x1.5, flags flipped, enums to the next value, lists extended).
template <options::Described O>
void ForEachPerturbedField(const O& base, const std::function<void(const std::string&, const O&)>& visit,
                           const std::string& path = "") {
  std::apply(
      [&](const auto&... field) {
        (
            [&] {
              using T = std::remove_cvref_t<decltype(base.*(field.member))>;
              const std::string name = path + std::string(field.name);
              if constexpr (options::Described<T>) {
                ForEachPerturbedField<T>(
                    base.*(field.member),
                    [&](const std::string& leaf, const T& changed) {
                      O copy = base;
                      copy.*(field.member) = changed;
                      visit(leaf, copy);
                    },
                    name + ".");
              } else {
                O copy = base;
                T& value = copy.*(field.member);
                if constexpr (std::is_same_v<T, bool>) {
                  value = !value;
                } else if constexpr (std::is_enum_v<T>) {
                  value = static_cast<T>(static_cast<int>(value) + 1);
                } else if constexpr (std::is_floating_point_v<T>) {
                  value = value == 0 ? T(1) : value * T(1.5);
                } else if constexpr (std::is_arithmetic_v<T>) {
                  value = value + 1;
                } else {
                  value.push_back(value.empty() ? typename T::value_type{} : value.back());
                }
                visit(name, copy);
              }
            }(),
            ...);
      },
      O::Fields());
}

}  // namespace galimo::testing
