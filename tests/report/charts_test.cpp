// The figures' tables and scripts (pure), and the dashboard's convergence chart rendered by the
// real gnuplot: one point element per generation, counted as charts.hpp documents.

#include "cli/report/charts.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "common/metrics/odometry_metrics.hpp"
#include "tests/report/report_test_util.hpp"

namespace galimo::report {
namespace {

using testing::SameDouble;
using testing::Synthetic;
using testing::XmlParser;

std::unique_ptr<testing::Element> ParseSvg(const std::string& svg) {
  XmlParser parser(svg);
  std::unique_ptr<testing::Element> root = parser.Parse();
  EXPECT_TRUE(root) << parser.error();
  if (root) {
    EXPECT_EQ(root->name, "svg");
  }
  return root;
}

// document.querySelectorAll('#<id> use').length, as ConvergenceSvg's comment says.
int CountUses(const testing::Element& root, const std::string& id) {
  const testing::Element* group = root.FindById(id);
  if (group == nullptr) return -1;
  std::vector<const testing::Element*> uses;
  group->Collect("use", &uses);
  return int(uses.size());
}

int CountIds(const testing::Element& e, const std::string& id) {
  int n = e.attributes.count("id") && e.attributes.at("id") == id ? 1 : 0;
  for (const auto& child : e.children) n += CountIds(*child, id);
  return n;
}

TEST(CsvText, WritesHeaderExactNumbersEmptyMissingAndQuotedTexts) {
  DataTable table{"t", {"a", "b,c", "d"}, {}};
  table.blocks.push_back({{1.0 / 3.0, std::monostate{}, std::string("plain")}});
  table.blocks.push_back({{-0.0, 1e300, std::string("say \"hi\", ok")},
                          {std::nan(""), -INFINITY, std::string("")}});
  EXPECT_EQ(CsvText(table),
            "a,\"b,c\",d\n"
            "0.33333333333333331,,plain\n"
            "-0,1.0000000000000001e+300,\"say \"\"hi\"\", ok\"\n"
            "nan,-inf,\n");
  EXPECT_EQ(table.RowCount(), 3);
}

TEST(GnuplotScript, DatablocksHaveNoHeaderTwoBlankLinesBetweenBlocksAndSafeTexts) {
  FigureSpec figure;
  figure.name = "f";
  figure.tables.push_back({"t", {"a", "b"}, {}});
  figure.tables[0].blocks.push_back({{std::string("x y,z"), 0.5}});
  figure.tables[0].blocks.push_back({{std::string("w"), std::nan("")}, {std::monostate{}, 2.0}});
  figure.script = "plot $t index 1 using 2\n";
  const std::string svg = GnuplotScript(figure, ChartFormat::kSvg, {});
  EXPECT_NE(svg.find("set terminal svg size 252,187 dynamic"), std::string::npos) << svg;
  EXPECT_NE(svg.find("$t << EOD\nx_y_z,0.5\n\n\nw,\n,2\nEOD\nplot $t index 1 using 2\n"),
            std::string::npos) << svg;
  const std::string pdf = GnuplotScript(figure, ChartFormat::kPdf, {});
  EXPECT_NE(pdf.find("set terminal pdfcairo size 3.5in,2.6000000000000001in"), std::string::npos);
}

TEST(RenderOptions, NamesTheBadField) {
  RenderOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.timeout_s = 0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("timeout_s"), std::string::npos) << why;
  options = {};
  options.gnuplot = "";
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("gnuplot"), std::string::npos) << why;
}

class ConvergenceSvgTest : public ::testing::TestWithParam<int> {};

TEST_P(ConvergenceSvgTest, HasExactlyOnePointElementPerGeneration) {
  ReportData live;  // what a dashboard has of a running job: the history only
  for (int g = 0; g < GetParam(); ++g) live.history.push_back(testing::MakeGeneration(g, 0));
  StatusOr<std::string> svg = ConvergenceSvg(live);
  ASSERT_TRUE(svg.ok()) << svg.message();
  auto root = ParseSvg(*svg);
  ASSERT_TRUE(root);
  EXPECT_EQ(CountIds(*root, "gnuplot_plot_1"), 1);
  EXPECT_EQ(CountUses(*root, "gnuplot_plot_1"), GetParam());
  const std::string text = root->AllText();
  EXPECT_NE(text.find("generation"), std::string::npos);
  EXPECT_NE(text.find("best"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Generations, ConvergenceSvgTest, ::testing::Values(1, 7, 23));

TEST(ConvergenceSvg, WithoutAGenerationIsAnEmptyFrameSayingSo) {
  StatusOr<std::string> svg = ConvergenceSvg(ReportData{});
  ASSERT_TRUE(svg.ok()) << svg.message();
  auto root = ParseSvg(*svg);
  ASSERT_TRUE(root);
  EXPECT_EQ(CountUses(*root, "gnuplot_plot_1"), 0);
  EXPECT_NE(root->AllText().find("no generation has finished yet"), std::string::npos);
}

TEST(ConvergenceSvg, WithoutGnuplotSaysWhichPackageToInstall) {
  RenderOptions options;
  options.gnuplot = "/nonexistent/gnuplot";
  StatusOr<std::string> svg = ConvergenceSvg(Synthetic(), options);
  ASSERT_FALSE(svg.ok());
  EXPECT_NE(svg.message().find("gnuplot-nox"), std::string::npos) << svg.message();
  EXPECT_NE(svg.message().find("'convergence'"), std::string::npos) << svg.message();
}

TEST(RenderFigure, AGnuplotErrorNamesTheFigureAndQuotesGnuplot) {
  FigureSpec figure;
  figure.name = "broken";
  figure.script = "plot $nothing using 1:2\n";
  StatusOr<std::string> svg = RenderFigure(figure, ChartFormat::kSvg);
  ASSERT_FALSE(svg.ok());
  EXPECT_NE(svg.message().find("'broken'"), std::string::npos) << svg.message();
  EXPECT_NE(svg.message().find("no datablock named $nothing"), std::string::npos) << svg.message();
}

TEST(Figures, MissingDataGiveAReasonNotAnError) {
  ReportData data;
  data.history.push_back(testing::MakeGeneration(0, 0));  // no population stored
  data.runs.push_back({"04", false, testing::WeavingPath(30, 0.1), {}, {}, {}, {}});  // 36 m only
  for (auto build : {ParametersFigure, SensitivityFigure, TimingFigure, ApeFigure,
                     ErrorsLengthFigure, ErrorsSpeedFigure}) {
    StatusOr<FigureSpec> figure = build(data);
    ASSERT_TRUE(figure.ok()) << figure.message();
    EXPECT_FALSE(figure->available()) << figure->name;
    EXPECT_FALSE(figure->missing.empty()) << figure->name;
  }
  StatusOr<FigureSpec> trajectories = TrajectoriesFigure(data);  // the ground truth alone
  ASSERT_TRUE(trajectories.ok());
  EXPECT_TRUE(trajectories->available());
  EXPECT_FALSE(TrajectoriesFigure(ReportData{})->available());
  EXPECT_FALSE(ConvergenceFigure(ReportData{})->available());
}

TEST(Figures, AnEstimateOfTheWrongLengthIsAnErrorNamingFigureAndSequence) {
  ReportData data = Synthetic();
  data.runs[0].tuned.pop_back();
  for (auto build : {ErrorsLengthFigure, ApeFigure}) {
    StatusOr<FigureSpec> figure = build(data);
    ASSERT_FALSE(figure.ok());
    EXPECT_NE(figure.message().find("sequence 04"), std::string::npos) << figure.message();
    EXPECT_NE(figure.message().find("tuned"), std::string::npos) << figure.message();
  }
  EXPECT_NE(ReportFigures(data).message().find("'ape'"), std::string::npos);
}

// The errors figures hold exactly what ComputeKittiErrors gives for each pooled set.
TEST(Figures, ErrorsAgainstLengthAreTheDevkitPerLengthErrorsOfEachSet) {
  const ReportData data = Synthetic();
  StatusOr<FigureSpec> figure = ErrorsLengthFigure(data);
  ASSERT_TRUE(figure.ok()) << figure.message();
  const DataTable& table = figure->tables.at(0);
  ASSERT_EQ(table.blocks.size(), 4u);  // fitness stock, tuned; holdout stock, tuned
  for (size_t b = 0; b < 4; ++b) {
    const SequenceRun& run = data.runs[b / 2];
    const Trajectory& est = b % 2 ? run.tuned : run.stock;
    const KittiErrors expected = *ComputeKittiErrors(run.ground_truth, est);
    ASSERT_EQ(table.blocks[b].size(), expected.per_length.size());
    for (size_t i = 0; i < expected.per_length.size(); ++i) {
      const Row& row = table.blocks[b][i];
      EXPECT_EQ(std::get<std::string>(row[0]), run.holdout ? "holdout" : "fitness");
      EXPECT_EQ(std::get<double>(row[2]), expected.per_length[i].length_m);
      EXPECT_EQ(std::get<double>(row[4]), expected.per_length[i].t_err_pct);
      EXPECT_EQ(std::get<double>(row[5]), expected.per_length[i].r_err_deg_per_m);
    }
  }
  // Scale errors of 3 % and 1 % show as t_err of about 3 % and 1 % (the weave shortens chords).
  EXPECT_NEAR(std::get<double>(table.blocks[0][0][4]), 3.0, 0.1);
  EXPECT_NEAR(std::get<double>(table.blocks[1][0][4]), 1.0, 0.05);
}

TEST(Figures, ErrorsAgainstSpeedAreTheDevkitPerSpeedErrorsOfEachSet) {
  const ReportData data = Synthetic();
  StatusOr<FigureSpec> figure = ErrorsSpeedFigure(data);
  ASSERT_TRUE(figure.ok()) << figure.message();
  const DataTable& table = figure->tables.at(0);
  ASSERT_EQ(table.blocks.size(), 4u);
  for (size_t b = 0; b < 4; ++b) {
    const SequenceRun& run = data.runs[b / 2];
    const KittiErrors expected = *ComputeKittiErrors(run.ground_truth, b % 2 ? run.tuned : run.stock);
    ASSERT_EQ(table.blocks[b].size(), expected.per_speed.size());
    for (size_t i = 0; i < expected.per_speed.size(); ++i) {
      const Row& row = table.blocks[b][i];
      const SpeedErrors& v = expected.per_speed[i];
      EXPECT_EQ(std::get<std::string>(row[1]), b % 2 ? "tuned" : "stock");
      EXPECT_EQ(std::get<double>(row[2]), v.speed_mps);
      EXPECT_DOUBLE_EQ(std::get<double>(row[4]), 3.6 * (v.speed_mps + kKittiSpeedBinMps / 2));
      EXPECT_EQ(std::get<double>(row[5]), double(v.segments));
      EXPECT_EQ(std::get<double>(row[6]), v.t_err_pct);
      EXPECT_EQ(std::get<double>(row[7]), v.r_err_deg_per_m);
    }
  }
  // 1.2 m a frame at 10 Hz: every segment in the 10-12 m/s bin.
  ASSERT_EQ(table.blocks[0].size(), 1u);
  EXPECT_EQ(std::get<double>(table.blocks[0][0][2]), 10.0);
}

TEST(Figures, UtilisationCountsEveryBusySecondOnce) {
  ReportData data;
  // worker a busy over [0, 10] s, worker b over [0, 5] s: mean utilisation 75 %.
  data.timings = {{"a", 1000.0 + 4.0, 4.0}, {"a", 1000.0 + 10.0, 6.0}, {"b", 1000.0 + 5.0, 5.0}};
  StatusOr<FigureSpec> figure = TimingFigure(data);
  ASSERT_TRUE(figure.ok()) << figure.message();
  ASSERT_EQ(figure->tables.size(), 2u);
  const DataTable& u = figure->tables[1];
  ASSERT_EQ(u.blocks.size(), 3u);  // a, b, the mean
  double busy_a = 0, busy_b = 0, mean = 0;
  for (const Row& row : u.blocks[0]) busy_a += std::get<double>(row[3]);
  for (const Row& row : u.blocks[1]) busy_b += std::get<double>(row[3]);
  for (const Row& row : u.blocks[2]) mean += std::get<double>(row[4]) / u.blocks[2].size();
  EXPECT_NEAR(busy_a, 10.0, 1e-12);
  EXPECT_NEAR(busy_b, 5.0, 1e-12);
  EXPECT_NEAR(mean, 0.75, 1e-12);
  EXPECT_TRUE(SameDouble(testing::ReadCsv(CsvText(figure->tables[0]))[1][4], 1004.0));
}

}  // namespace
}  // namespace galimo::report
