#pragma once
// The five tuned LIMO backend parameters, the one table that describes them, and the 55-bit
// chromosome that encodes them (seed paper: 5 genes x 11 bits, most significant bit first).
// Pure code: values in, values out.

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>

#include "common/enum_names.hpp"
#include "common/status.hpp"

namespace galimo {

// The parameters the GA tunes. Defaults are the stock LIMO values (0.95 / 400 / 400 / 400 / 0.9).
struct LimoParams {
  double outlier_rejection_quantile = 0.95;  // fraction of landmarks kept per trimming round, [0, 1]
  int max_number_landmarks_near_bin = 400;   // landmarks kept <= 15 m from the keyframe path, [0, 999]
  int max_number_landmarks_middle_bin = 400; // landmarks kept 15-40 m from the path, [0, 999]
  int max_number_landmarks_far_bin = 400;    // landmarks kept > 40 m from the path, [0, 999]
  double shrubbery_weight = 0.9;             // loss weight of vegetation / terrain landmarks, [0, 1]

  friend bool operator==(const LimoParams&, const LimoParams&) = default;
};

inline constexpr int kNumParams = 5;
using ParamValues = std::array<double, kNumParams>;

// One row of the parameter table. The table drives decoding, encoding, bounds checks, the CLI,
// YAML keys and the documentation; nothing else lists the parameters.
struct ParamSpec {
  std::string_view name;         // YAML / JSON key, equal to the LimoParams member name
  std::string_view description;  // one line for --help and docs
  double min;                    // inclusive lower bound
  double max;                    // inclusive upper bound
  double step;                   // resolution of the value (1 for the integer bins)
  double stock;                  // the stock LIMO value
  bool integer;                  // whether the member is an int
  double (*get)(const LimoParams&);
  void (*set)(LimoParams&, double);
};

extern const std::array<ParamSpec, kNumParams> kParamTable;

// The parameters as values in table order, and back. FromValues checks every bound and that the
// integer parameters are integral; the message names the parameter.
ParamValues ToValues(const LimoParams& params);
StatusOr<LimoParams> FromValues(std::span<const double> values);

// Every value in range and, for the bins, integral.
Status ValidateParams(const LimoParams& params);

// "0.95,400,400,400,0.9": shortest exact text of each value, in table order.
std::string FormatValues(const LimoParams& params);
// Parses "d,near,middle,far,mu" (the format above); the message says which field is wrong.
StatusOr<LimoParams> ParseValues(std::string_view text);

// ---------------------------------------------------------------------------------------------
// Chromosome: 55 bits, written as 55 characters of '0'/'1'. Character i is bit i (0-based, the
// most significant bit of gene 0 first). Gene g covers bits [11 g, 11 g + 11).
class Chromosome {
 public:
  static constexpr int kNumBits = 55;
  static constexpr int kGeneBits = 11;
  static constexpr std::uint32_t kGeneMax = (1u << kGeneBits) - 1;  // 2047

  Chromosome() = default;  // all zeros
  static StatusOr<Chromosome> Parse(std::string_view text);
  static Chromosome FromGenes(const std::array<std::uint32_t, kNumParams>& genes);

  bool bit(int i) const { return (word_ >> (kNumBits - 1 - i)) & 1u; }
  void set_bit(int i, bool value);
  void flip_bit(int i) { word_ ^= std::uint64_t{1} << (kNumBits - 1 - i); }
  std::uint32_t gene(int g) const;
  // Bits [first, first + count) read as an unsigned integer, most significant first.
  std::uint32_t BitsAsInt(int first, int count) const;

  std::string ToString() const;
  std::uint64_t word() const { return word_; }  // bit i of the text is bit (54 - i) of the word

  friend bool operator==(const Chromosome&, const Chromosome&) = default;
  friend auto operator<=>(const Chromosome&, const Chromosome&) = default;

 private:
  std::uint64_t word_ = 0;
};

enum class Decoding {
  kScaled,     // gene g in [0, 2047] scaled onto the full range: round(1000 g / 2047) / 1000, round(999 g / 2047)
  kReference,  // what the seed paper's published ga.py really does (10/11/10/10/10-bit slices, clamps)
};

inline constexpr EnumName<Decoding> kDecodingNames[] = {{Decoding::kScaled, "scaled"},
                                                       {Decoding::kReference, "reference"}};
inline std::string_view ToString(Decoding decoding) { return NameOf(kDecodingNames, decoding); }
inline StatusOr<Decoding> ParseDecoding(std::string_view text) {
  return ParseEnum(kDecodingNames, text, "decoding");
}

LimoParams Decode(const Chromosome& chromosome, Decoding decoding = Decoding::kScaled);

// The scaled chromosome whose decoding is nearest to `params`, per gene (ties: the smaller gene).
// Precondition: ValidateParams(params).ok().
Chromosome EncodeNearest(const LimoParams& params);

}  // namespace galimo

template <>
struct std::hash<galimo::Chromosome> {
  std::size_t operator()(const galimo::Chromosome& c) const noexcept {
    return std::hash<std::uint64_t>{}(c.word());
  }
};
