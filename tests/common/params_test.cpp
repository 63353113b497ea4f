#include "common/params/limo_params.hpp"

#include <gtest/gtest.h>

namespace galimo {
namespace {

TEST(ParamTable, HasTheFiveParametersInGeneOrderWithStockDefaults) {
  const char* names[] = {"outlier_rejection_quantile", "max_number_landmarks_near_bin",
                         "max_number_landmarks_middle_bin", "max_number_landmarks_far_bin",
                         "shrubbery_weight"};
  const LimoParams stock;
  for (int i = 0; i < kNumParams; ++i) {
    EXPECT_EQ(kParamTable[i].name, names[i]);
    EXPECT_EQ(kParamTable[i].get(stock), kParamTable[i].stock);
  }
  EXPECT_EQ(FormatValues(stock), "0.95,400,400,400,0.9");
}

TEST(Chromosome, ParseRejectsWrongLengthAndCharacters) {
  EXPECT_FALSE(Chromosome::Parse("0101").ok());
  std::string bad(55, '0');
  bad[17] = '2';
  const auto parsed = Chromosome::Parse(bad);
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.message().find("character 17"), std::string::npos);
}

TEST(Chromosome, TextRoundTripAndGenesAreMostSignificantBitFirst) {
  const std::string text = "10000000000" "00000000001" "11111111111" "01010101010" "00000000000";
  const auto c = Chromosome::Parse(text);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->ToString(), text);
  EXPECT_EQ(c->gene(0), 1024u);
  EXPECT_EQ(c->gene(1), 1u);
  EXPECT_EQ(c->gene(2), 2047u);
  EXPECT_EQ(c->gene(3), 0b01010101010u);
  EXPECT_EQ(c->gene(4), 0u);
}

TEST(Decode, ScaledMapsGeneRangeOntoParameterRange) {
  const Chromosome all_ones = Chromosome::FromGenes({2047, 2047, 2047, 2047, 2047});
  const LimoParams p = Decode(all_ones);
  EXPECT_EQ(p.outlier_rejection_quantile, 1.0);
  EXPECT_EQ(p.max_number_landmarks_near_bin, 999);
  EXPECT_EQ(p.shrubbery_weight, 1.0);
  EXPECT_EQ(Decode(Chromosome()), (LimoParams{0.0, 0, 0, 0, 0.0}));
  // g = 1024: quantile round(1000*1024/2047)/1000 = 0.5, bin round(999*1024/2047) = 500.
  const LimoParams half = Decode(Chromosome::FromGenes({1024, 1024, 1024, 1024, 1024}));
  EXPECT_DOUBLE_EQ(half.outlier_rejection_quantile, 0.5);
  EXPECT_EQ(half.max_number_landmarks_middle_bin, 500);
}

TEST(Decode, ReferenceUsesTheSeedCodeSlicesAndClamps) {
  // quantile bits 0..9 = 1111101000 (1000) -> 1.0; bit 10 unused (set, must not matter);
  // near bits 11..21 = 11111111111 (2047) -> 999; middle bits 23..32 = 0100101100 (300);
  // far bits 34..43 = 0000000001 (1); weight bits 45..54 = 1110000100 (900) -> 0.9.
  const std::string text = "1111101000" "1" "11111111111" "1" "0100101100" "1" "0000000001" "1" "1110000100";
  ASSERT_EQ(text.size(), 55u);
  const auto c = Chromosome::Parse(text);
  ASSERT_TRUE(c.ok());
  const LimoParams p = Decode(*c, Decoding::kReference);
  EXPECT_EQ(p.outlier_rejection_quantile, 1.0);
  EXPECT_EQ(p.max_number_landmarks_near_bin, 999);
  EXPECT_EQ(p.max_number_landmarks_middle_bin, 300);
  EXPECT_EQ(p.max_number_landmarks_far_bin, 1);
  EXPECT_DOUBLE_EQ(p.shrubbery_weight, 0.9);
  // Unused bits change nothing.
  std::string other = text;
  for (int i : {10, 22, 33, 44}) other[i] = '0';
  EXPECT_EQ(Decode(*Chromosome::Parse(other), Decoding::kReference), p);
}

TEST(EncodeNearest, StockParametersRoundTrip) {
  const LimoParams stock;
  const LimoParams decoded = Decode(EncodeNearest(stock));
  EXPECT_DOUBLE_EQ(decoded.outlier_rejection_quantile, 0.95);
  EXPECT_EQ(decoded.max_number_landmarks_near_bin, 400);
  EXPECT_EQ(decoded.max_number_landmarks_middle_bin, 400);
  EXPECT_EQ(decoded.max_number_landmarks_far_bin, 400);
  EXPECT_DOUBLE_EQ(decoded.shrubbery_weight, 0.9);
}

TEST(EncodeNearest, EveryDecodedChromosomeIsAFixedPoint) {
  for (std::uint32_t g = 0; g <= Chromosome::kGeneMax; g += 7) {
    const LimoParams p = Decode(Chromosome::FromGenes({g, g, g, g, g}));
    EXPECT_EQ(Decode(EncodeNearest(p)), p) << "gene " << g;
  }
}

TEST(ParseValues, NamesTheBadField) {
  EXPECT_TRUE(ParseValues("0.95,400,400,400,0.9").ok());
  auto r = ParseValues("0.95,400,abc,400,0.9");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("max_number_landmarks_middle_bin"), std::string::npos);
  r = ParseValues("1.5,400,400,400,0.9");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("outlier_rejection_quantile"), std::string::npos);
  r = ParseValues("0.9,400.5,400,400,0.9");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("integer"), std::string::npos);
  EXPECT_FALSE(ParseValues("0.9,400,400,400").ok());
  EXPECT_FALSE(ParseValues("0.9,400,400,400,0.9,1").ok());
}

}  // namespace
}  // namespace galimo
