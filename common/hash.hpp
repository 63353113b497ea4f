#pragma once
// FNV-1a 64 (Fowler, Noll, Vo): the one digest galimo uses for identities that must agree across
// machines and compilers (dataset and options fingerprints, cache file names, pipeline hashes).
// Not a cryptographic hash: it names things, it does not authenticate them.

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace galimo {

class Fnv1a64 {
 public:
  static constexpr std::uint64_t kOffsetBasis = 14695981039346656037ULL;
  static constexpr std::uint64_t kPrime = 1099511628211ULL;

  Fnv1a64& Add(std::string_view bytes) {
    for (const char c : bytes) {
      hash_ ^= static_cast<unsigned char>(c);
      hash_ *= kPrime;
    }
    return *this;
  }
  std::uint64_t value() const { return hash_; }
  // 16 lower-case hex digits.
  std::string Hex() const {
    char text[17];
    std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash_));
    return text;
  }

 private:
  std::uint64_t hash_ = kOffsetBasis;
};

inline std::uint64_t Fnv1a(std::string_view bytes) { return Fnv1a64().Add(bytes).value(); }
inline std::string Fnv1aHex(std::string_view bytes) { return Fnv1a64().Add(bytes).Hex(); }

}  // namespace galimo
