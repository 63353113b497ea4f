#include "common/params/limo_params.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

namespace galimo {

const std::array<ParamSpec, kNumParams> kParamTable = {{
    {"outlier_rejection_quantile",
     "share of landmarks kept per residual type in each trimmed solve (1 = no trimming)", 0.0, 1.0,
     0.001, 0.95, false, [](const LimoParams& p) { return p.outlier_rejection_quantile; },
     [](LimoParams& p, double v) { p.outlier_rejection_quantile = v; }},
    {"max_number_landmarks_near_bin",
     "landmarks kept within 15 m of the keyframe path (largest accumulated flow first)", 0.0, 999.0,
     1.0, 400.0, true,
     [](const LimoParams& p) { return double(p.max_number_landmarks_near_bin); },
     [](LimoParams& p, double v) { p.max_number_landmarks_near_bin = int(std::lround(v)); }},
    {"max_number_landmarks_middle_bin",
     "landmarks kept 15-40 m from the keyframe path (seeded random draw)", 0.0, 999.0, 1.0, 400.0,
     true, [](const LimoParams& p) { return double(p.max_number_landmarks_middle_bin); },
     [](LimoParams& p, double v) { p.max_number_landmarks_middle_bin = int(std::lround(v)); }},
    {"max_number_landmarks_far_bin",
     "landmarks kept over 40 m from the keyframe path (longest tracks first)", 0.0, 999.0, 1.0,
     400.0, true, [](const LimoParams& p) { return double(p.max_number_landmarks_far_bin); },
     [](LimoParams& p, double v) { p.max_number_landmarks_far_bin = int(std::lround(v)); }},
    {"shrubbery_weight", "loss weight of vegetation and terrain landmarks", 0.0, 1.0, 0.001, 0.9,
     false, [](const LimoParams& p) { return p.shrubbery_weight; },
     [](LimoParams& p, double v) { p.shrubbery_weight = v; }},
}};

ParamValues ToValues(const LimoParams& params) {
  ParamValues values{};
  for (int i = 0; i < kNumParams; ++i) values[i] = kParamTable[i].get(params);
  return values;
}

namespace {

Status CheckValue(const ParamSpec& spec, double value) {
  char buffer[160];
  if (!std::isfinite(value) || value < spec.min || value > spec.max) {
    std::snprintf(buffer, sizeof buffer, "%s = %g is outside [%g, %g]", spec.name.data(), value,
                  spec.min, spec.max);
    return Status::Error(buffer);
  }
  if (spec.integer && value != std::floor(value)) {
    std::snprintf(buffer, sizeof buffer, "%s = %g must be an integer", spec.name.data(), value);
    return Status::Error(buffer);
  }
  return Status::Ok();
}

// Gene value -> parameter value under the scaled decoding.
double ScaledValue(const ParamSpec& spec, std::uint32_t gene) {
  const double fraction = double(gene) / double(Chromosome::kGeneMax);
  if (spec.integer) return std::round(spec.max * fraction);
  return std::round(1000.0 * fraction) / 1000.0;
}

}  // namespace

StatusOr<LimoParams> FromValues(std::span<const double> values) {
  if (values.size() != kNumParams) {
    return Status::Error("expected " + std::to_string(kNumParams) + " values, got " +
                         std::to_string(values.size()));
  }
  LimoParams params;
  for (int i = 0; i < kNumParams; ++i) {
    if (Status s = CheckValue(kParamTable[i], values[i]); !s.ok()) return s;
    kParamTable[i].set(params, values[i]);
  }
  return params;
}

Status ValidateParams(const LimoParams& params) {
  for (const ParamSpec& spec : kParamTable) {
    if (Status s = CheckValue(spec, spec.get(params)); !s.ok()) return s;
  }
  return Status::Ok();
}

std::string FormatValues(const LimoParams& params) {
  std::string text;
  for (int i = 0; i < kNumParams; ++i) {
    char buffer[32];
    auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, kParamTable[i].get(params));
    if (i > 0) text += ',';
    text.append(buffer, end);
  }
  return text;
}

StatusOr<LimoParams> ParseValues(std::string_view text) {
  ParamValues values{};
  std::size_t start = 0;
  for (int i = 0; i < kNumParams; ++i) {
    const std::size_t comma = text.find(',', start);
    const bool last = i == kNumParams - 1;
    if (last != (comma == std::string_view::npos)) {
      return Status::Error("expected " + std::to_string(kNumParams) +
                           " comma-separated values (d,near,middle,far,mu), got '" +
                           std::string(text) + "'");
    }
    const std::string_view field = text.substr(start, last ? text.npos : comma - start);
    auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), values[i]);
    if (ec != std::errc() || ptr != field.data() + field.size() || field.empty()) {
      return Status::Error("value " + std::to_string(i + 1) + " (" +
                           std::string(kParamTable[i].name) + ") is not a number: '" +
                           std::string(field) + "'");
    }
    start = comma + 1;
  }
  return FromValues(values);
}

// ---------------------------------------------------------------------------------------------

StatusOr<Chromosome> Chromosome::Parse(std::string_view text) {
  if (text.size() != kNumBits) {
    return Status::Error("a chromosome has " + std::to_string(kNumBits) + " bits, got " +
                         std::to_string(text.size()) + " characters");
  }
  Chromosome c;
  for (int i = 0; i < kNumBits; ++i) {
    if (text[i] != '0' && text[i] != '1') {
      return Status::Error("chromosome character " + std::to_string(i) + " is '" +
                           std::string(1, text[i]) + "', expected '0' or '1'");
    }
    c.set_bit(i, text[i] == '1');
  }
  return c;
}

Chromosome Chromosome::FromGenes(const std::array<std::uint32_t, kNumParams>& genes) {
  Chromosome c;
  for (int g = 0; g < kNumParams; ++g) {
    for (int b = 0; b < kGeneBits; ++b) {
      c.set_bit(g * kGeneBits + b, (genes[g] >> (kGeneBits - 1 - b)) & 1u);
    }
  }
  return c;
}

void Chromosome::set_bit(int i, bool value) {
  const std::uint64_t mask = std::uint64_t{1} << (kNumBits - 1 - i);
  word_ = value ? (word_ | mask) : (word_ & ~mask);
}

std::uint32_t Chromosome::BitsAsInt(int first, int count) const {
  std::uint32_t v = 0;
  for (int i = first; i < first + count; ++i) v = (v << 1) | (bit(i) ? 1u : 0u);
  return v;
}

std::uint32_t Chromosome::gene(int g) const { return BitsAsInt(g * kGeneBits, kGeneBits); }

std::string Chromosome::ToString() const {
  std::string text(kNumBits, '0');
  for (int i = 0; i < kNumBits; ++i) text[i] = bit(i) ? '1' : '0';
  return text;
}



LimoParams Decode(const Chromosome& c, Decoding decoding) {
  LimoParams p;
  if (decoding == Decoding::kScaled) {
    for (int g = 0; g < kNumParams; ++g) kParamTable[g].set(p, ScaledValue(kParamTable[g], c.gene(g)));
    return p;
  }
  // ga.py: genome[0:10], [11:22], [23:33], [34:44], [45:55]; bits 10, 22, 33, 44 unused
  // (docs/design.md, "The five parameters and the chromosome").
  p.outlier_rejection_quantile = std::min(c.BitsAsInt(0, 10) / 1000.0, 1.0);
  p.max_number_landmarks_near_bin = int(std::min<std::uint32_t>(c.BitsAsInt(11, 11), 999));
  p.max_number_landmarks_middle_bin = int(std::min<std::uint32_t>(c.BitsAsInt(23, 10), 999));
  p.max_number_landmarks_far_bin = int(std::min<std::uint32_t>(c.BitsAsInt(34, 10), 999));
  p.shrubbery_weight = std::min(c.BitsAsInt(45, 10) / 1000.0, 1.0);
  return p;
}

Chromosome EncodeNearest(const LimoParams& params) {
  std::array<std::uint32_t, kNumParams> genes{};
  for (int g = 0; g < kNumParams; ++g) {
    const ParamSpec& spec = kParamTable[g];
    const double target = spec.get(params);
    double best_error = std::numeric_limits<double>::infinity();
    for (std::uint32_t gene = 0; gene <= Chromosome::kGeneMax; ++gene) {
      const double error = std::abs(ScaledValue(spec, gene) - target);
      if (error < best_error) {
        best_error = error;
        genes[g] = gene;
      }
    }
  }
  return Chromosome::FromGenes(genes);
}

}  // namespace galimo
