// WriteReport on a synthetic job (known trajectories, a sensitivity sweep, timings) with the real
// gnuplot: every file, well-formed SVGs with their labels and legends, one point per generation,
// CSV data equal to the input bit for bit, an index.html without external references, and
// figures without data left out with a note.

#include "cli/report/report_writer.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "tests/report/report_test_util.hpp"

namespace galimo::report {
namespace {

namespace fs = std::filesystem;
using testing::ReadCsv;
using testing::SameDouble;

const char* const kFigures[] = {"convergence", "parameters",   "trajectories", "ape",
                                "errors_length", "errors_speed", "sensitivity",  "timing"};
const char* const kTables[] = {"convergence", "parameters", "trajectories", "ape",
                               "errors_length", "errors_speed", "sensitivity", "timing",
                               "timing_utilisation"};

std::string ReadText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The text of every <text> element of an SVG (none if it does not parse).
std::set<std::string> TextsOf(const std::string& svg) {
  testing::XmlParser parser(svg);
  std::unique_ptr<testing::Element> root = parser.Parse();
  std::set<std::string> shown;
  if (!root) return shown;
  std::vector<const testing::Element*> texts;
  root->Collect("text", &texts);
  for (const testing::Element* text : texts) shown.insert(text->AllText());
  return shown;
}

fs::path ScratchDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("galimo-report-test-" + std::to_string(::getpid()) + "-" + name);
  fs::remove_all(dir);
  return dir;
}

// One full report, written once for the suite (each write runs gnuplot 16 times). Its status is
// checked in SetUp: a failed assertion in SetUpTestSuite would mark every test skipped, which
// CTest reports as not run instead of failed.
class WriteReportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    data_ = new ReportData(testing::Synthetic());
    dir_ = new fs::path(ScratchDir("full"));
    written_ = new Status(WriteReport(*data_, *dir_));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete written_;
    delete dir_;
    delete data_;
  }
  void SetUp() override { ASSERT_TRUE(written_->ok()) << written_->message(); }
  static std::vector<std::vector<std::string>> Csv(const std::string& table) {
    return ReadCsv(ReadText(*dir_ / "data" / (table + ".csv")));
  }
  static ReportData* data_;
  static fs::path* dir_;
  static Status* written_;
};
ReportData* WriteReportTest::data_ = nullptr;
fs::path* WriteReportTest::dir_ = nullptr;
Status* WriteReportTest::written_ = nullptr;

TEST_F(WriteReportTest, WritesIndexEveryFigureAsSvgAndPdfAndEveryTableAsCsv) {
  EXPECT_GT(fs::file_size(*dir_ / "index.html"), 10000u);
  for (const char* figure : kFigures) {
    const fs::path stem = *dir_ / "figures" / figure;
    ASSERT_TRUE(fs::exists(stem.string() + ".svg")) << figure;
    ASSERT_TRUE(fs::exists(stem.string() + ".pdf")) << figure;
    EXPECT_EQ(ReadText(stem.string() + ".pdf").substr(0, 5), "%PDF-") << figure;
  }
  for (const char* table : kTables) {
    EXPECT_TRUE(fs::exists(*dir_ / "data" / (std::string(table) + ".csv"))) << table;
  }
  // Nothing else: no temporary files left behind.
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(*dir_)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1 + 2 * 8 + 9);
}

TEST_F(WriteReportTest, EverySvgIsWellFormedWithItsAxisLabelsAndLegendEntries) {
  const std::map<std::string, std::vector<std::string>> expected = {
      {"convergence", {"generation", "fitness [1/%]", "best", "mean", "worst", "stock", "holdout"}},
      {"parameters", {"outlier_rejection_quantile", "max_number_landmarks_near_bin",
                      "max_number_landmarks_middle_bin", "max_number_landmarks_far_bin",
                      "shrubbery_weight", "landmarks [count]", "fraction [1]", "generation",
                      "individual", "best of its generation", "stock", "fitness of the population"}},
      {"trajectories", {"x [m]", "z [m]", "ground truth", "stock", "tuned",
                        "sequence 04 (fitness)", "sequence 00 (holdout)"}},
      {"ape", {"frame", "position error [m]", "sequence 04 (fitness)", "sequence 00 (holdout)"}},
      {"errors_length", {"path length [m]", "t_err [%]", "r_err [deg/m]", "stock, fitness (04)",
                         "tuned, fitness (04)", "stock, holdout (00)", "tuned, holdout (00)"}},
      {"errors_speed", {"speed [km/h]", "t_err [%]", "r_err [deg/m]", "tuned, holdout (00)"}},
      {"sensitivity", {"around best", "around stock", "best's own value", "stock's own value",
                       "shrubbery_weight", "fitness [1/%]", "fraction [1]", "landmarks [count]"}},
      {"timing", {"evaluation time [s]", "busy time / wall time [%]", "each worker",
                  "mean over workers", "wall clock since the first task started [s]"}},
  };
  for (const auto& [figure, labels] : expected) {
    const std::string svg = ReadText(*dir_ / "figures" / (figure + ".svg"));
    testing::XmlParser parser(svg);
    std::unique_ptr<testing::Element> root = parser.Parse();
    ASSERT_TRUE(root) << figure << ": " << parser.error();
    EXPECT_EQ(root->name, "svg") << figure;
    EXPECT_EQ(root->attributes["xmlns"], "http://www.w3.org/2000/svg") << figure;
    const std::set<std::string> shown = TextsOf(svg);
    for (const std::string& label : labels) EXPECT_TRUE(shown.count(label)) << figure << ": " << label;
  }
  // The legend of the per-frame error gives each RMSE, equal to the table's APE.
  const std::string ape = ReadText(*dir_ / "figures" / "ape.svg");
  char rmse[64];
  std::snprintf(rmse, sizeof rmse, "stock (RMSE %.3f m)", *data_->runs[0].stock_errors.ape_rmse_m);
  EXPECT_NE(ape.find(rmse), std::string::npos) << rmse;
}

// Readable at a glance: every text inside the figure and clear of every other text (titles,
// axis labels, tick labels and legend entries of all panels).
TEST_F(WriteReportTest, EveryTextIsInsideItsFigureAndClearOfTheOthers) {
  for (const char* figure : kFigures) {
    const std::string svg = ReadText(*dir_ / "figures" / (std::string(figure) + ".svg"));
    testing::XmlParser parser(svg);
    std::unique_ptr<testing::Element> root = parser.Parse();
    ASSERT_TRUE(root) << figure << ": " << parser.error();
    double width = 0, height = 0;
    std::sscanf(root->attributes["viewBox"].c_str(), "0 0 %lf %lf", &width, &height);
    ASSERT_GT(width * height, 0) << figure;
    std::vector<testing::TextBox> boxes;
    testing::CollectTextBoxes(*root, &boxes);
    EXPECT_GT(boxes.size(), 10u) << figure;
    for (size_t i = 0; i < boxes.size(); ++i) {
      const testing::TextBox& a = boxes[i];
      EXPECT_TRUE(a.x0 >= 0 && a.y0 >= 0 && a.x1 <= width && a.y1 <= height)
          << figure << ": '" << a.text << "' at " << a.x0 << "," << a.y0 << " .. " << a.x1 << ","
          << a.y1 << " leaves the " << width << " x " << height << " figure";
      for (size_t j = i + 1; j < boxes.size(); ++j) {
        EXPECT_FALSE(testing::Overlap(a, boxes[j]))
            << figure << ": '" << a.text << "' overlaps '" << boxes[j].text << "'";
      }
    }
  }
}

int BestPointsIn(const std::string& svg, const std::string& group_id) {
  testing::XmlParser parser(svg);
  std::unique_ptr<testing::Element> root = parser.Parse();
  if (!root) return -1;
  const testing::Element* group = root->FindById(group_id);
  if (!group) return -2;
  std::vector<const testing::Element*> uses;
  group->Collect("use", &uses);
  return int(uses.size());
}

TEST_F(WriteReportTest, ConvergenceHasOnePointElementPerGenerationInFileAndIndex) {
  const int generations = int(data_->history.size());
  EXPECT_EQ(BestPointsIn(ReadText(*dir_ / "figures" / "convergence.svg"), "gnuplot_plot_1"),
            generations);
  const std::string html = ReadText(*dir_ / "index.html");
  const size_t start = html.find("<svg", html.find("id=\"figure-convergence\""));
  const size_t end = html.find("</svg>", start);
  ASSERT_NE(end, std::string::npos);
  EXPECT_EQ(BestPointsIn(html.substr(start, end + 6 - start), "convergence-gnuplot_plot_1"),
            generations);
}

TEST_F(WriteReportTest, CsvDataEqualTheInputBitForBit) {
  const auto convergence = Csv("convergence");
  ASSERT_EQ(convergence.size(), 1 + data_->history.size());
  EXPECT_EQ(convergence[0], (std::vector<std::string>{"generation", "best_fitness", "mean_fitness",
                                                      "worst_fitness", "stock_fitness",
                                                      "holdout_fitness"}));
  for (size_t g = 0; g < data_->history.size(); ++g) {
    const Generation& gen = data_->history[g];
    const auto& row = convergence[g + 1];
    EXPECT_TRUE(SameDouble(row[1], gen.best_fitness) && SameDouble(row[2], gen.mean_fitness) &&
                SameDouble(row[3], gen.worst_fitness) && SameDouble(row[4], *data_->stock_fitness))
        << g;
    EXPECT_TRUE(gen.holdout_fitness ? SameDouble(row[5], *gen.holdout_fitness) : row[5].empty()) << g;
  }
  const auto parameters = Csv("parameters");
  size_t r = 1;
  for (const Generation& gen : data_->history) {
    for (size_t i = 0; i < gen.population.size(); ++i, ++r) {
      ASSERT_LT(r, parameters.size());
      EXPECT_TRUE(SameDouble(parameters[r][2], gen.fitness[i]));
      for (int k = 0; k < kNumParams; ++k) {
        EXPECT_TRUE(SameDouble(parameters[r][4 + k], kParamTable[k].get(gen.population[i])))
            << parameters[r][4 + k];
      }
    }
  }
  EXPECT_EQ(r, parameters.size());
}

TEST_F(WriteReportTest, CsvTrajectoriesSensitivityAndTimingsEqualTheInputBitForBit) {
  const auto trajectories = Csv("trajectories");
  size_t r = 1;
  for (const SequenceRun& run : data_->runs) {
    for (const Trajectory* poses : {&run.ground_truth, &run.stock, &run.tuned}) {
      for (const Eigen::Isometry3d& T : *poses) {
        ASSERT_LT(r, trajectories.size());
        const auto& row = trajectories[r++];
        EXPECT_EQ(row[0], run.sequence);
        EXPECT_TRUE(SameDouble(row[4], T.translation().x()) && SameDouble(row[5], T.translation().y()) &&
                    SameDouble(row[6], T.translation().z()));
      }
    }
  }
  EXPECT_EQ(r, trajectories.size());
  const auto sensitivity = Csv("sensitivity");
  std::vector<std::pair<double, std::optional<double>>> sweeps;  // the "sweep" rows, in order
  for (size_t i = 1; i < sensitivity.size(); ++i) {
    if (sensitivity[i][3] != "sweep") continue;
    sweeps.push_back({std::strtod(sensitivity[i][4].c_str(), nullptr),
                      sensitivity[i][5].empty() ? std::nullopt
                                                : std::optional(std::strtod(sensitivity[i][5].c_str(), nullptr))});
  }
  size_t k = 0;
  for (int p = 0; p < kNumParams; ++p) {  // the table is in parameter order
    for (const SensitivityCurve& curve : data_->sensitivity) {
      if (curve.param != p) continue;
      for (size_t i = 0; i < curve.values.size(); ++i, ++k) {
        ASSERT_LT(k, sweeps.size());
        EXPECT_EQ(std::memcmp(&sweeps[k].first, &curve.values[i], sizeof(double)), 0);
        EXPECT_EQ(sweeps[k].second, curve.fitness[i]);
      }
    }
  }
  EXPECT_EQ(k, sweeps.size());
  const auto timing = Csv("timing");
  ASSERT_EQ(timing.size(), 1 + data_->timings.size());
  for (size_t i = 0; i < data_->timings.size(); ++i) {
    EXPECT_EQ(timing[i + 1][0], data_->timings[i].worker);
    EXPECT_TRUE(SameDouble(timing[i + 1][4], data_->timings[i].finished_unix_s) &&
                SameDouble(timing[i + 1][5], data_->timings[i].total_s));
  }
}

// Every "http://" or "https://" must be the value of an xmlns or xmlns:prefix attribute inside
// an <svg ...> start tag.
TEST_F(WriteReportTest, IndexHtmlHasNoExternalReferenceButTheSvgNamespaces) {
  const std::string html = ReadText(*dir_ / "index.html");
  const std::regex url("https?://");
  const std::regex xmlns_value(R"((^|\s)xmlns(:[A-Za-z_][-A-Za-z0-9_.]*)?\s*=\s*["']$)");
  int namespaces = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), url); it != std::sregex_iterator(); ++it) {
    const size_t at = size_t(it->position());
    const size_t tag = html.rfind('<', at);
    ASSERT_NE(tag, std::string::npos);
    const std::string before = html.substr(tag, at - tag);  // "<svg ... xmlns=\""
    EXPECT_EQ(before.rfind("<svg", 0), 0u) << "URL outside an <svg> tag at offset " << at;
    EXPECT_EQ(before.find('>'), std::string::npos) << "URL outside a start tag at offset " << at;
    EXPECT_TRUE(std::regex_search(before, xmlns_value)) << "URL not an xmlns value: " << before;
    const char quote = html[at - 1];
    const size_t close = html.find(quote, at);
    EXPECT_EQ(html.substr(at, close - at).find_first_of(" \t\n<>"), std::string::npos);
    ++namespaces;
  }
  EXPECT_EQ(namespaces, 2 * 8);  // svg and xlink, in each of the eight inline SVGs
  for (const char* external : {"<link", "<script", " src=", "@import", "url(http", "//cdn"}) {
    EXPECT_EQ(html.find(external), std::string::npos) << external;
  }
}

TEST_F(WriteReportTest, IndexHtmlInlinesEveryFigureWellFormedWithUniqueIds) {
  const std::string html = ReadText(*dir_ / "index.html");
  int svgs = 0;
  std::set<std::string> ids;
  for (size_t start = html.find("<svg"); start != std::string::npos; start = html.find("<svg", start + 1)) {
    const size_t end = html.find("</svg>", start) + 6;
    const std::string svg = html.substr(start, end - start);
    testing::XmlParser parser(svg);
    ASSERT_TRUE(parser.Parse()) << parser.error();
    ++svgs;
  }
  EXPECT_EQ(svgs, 8);
  const std::regex id(R"(\sid=["']([^"']+)["'])");
  int references = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), id); it != std::sregex_iterator(); ++it) {
    EXPECT_TRUE(ids.insert((*it)[1]).second) << "duplicate id " << (*it)[1];
  }
  const std::regex ref(R"((href=["']#|url\(#)([^"')]+))");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), ref); it != std::sregex_iterator(); ++it) {
    EXPECT_TRUE(ids.count((*it)[2])) << "reference to a missing id " << (*it)[2];
    ++references;
  }
  EXPECT_GT(references, 8);
}

TEST_F(WriteReportTest, IndexHtmlHasTitleSummaryAndTheStockAgainstTunedTable) {
  const std::string html = ReadText(*dir_ / "index.html");
  EXPECT_NE(html.find("<title>Tuning report: synthetic &lt;test&gt; &amp; co</title>"), std::string::npos);
  for (const char* text : {"job-0007", "t_err [%]", "r_err [deg/m]", "APE [m]", "holdout sequences",
                           "<td>04</td><td>fitness</td>", "<td>00</td><td>holdout</td>",
                           "max_number_landmarks_far_bin", "Figure 8: Timing."}) {
    EXPECT_NE(html.find(text), std::string::npos) << text;
  }
  char cell[32];
  std::snprintf(cell, sizeof cell, "<td>%.4g</td>", *data_->runs[1].stock_errors.t_err_pct);
  EXPECT_NE(html.find(cell), std::string::npos) << cell;
  // Parameter values to their step (0.001), not to 17 digits.
  std::snprintf(cell, sizeof cell, "<td>%.3f</td>", data_->best_params.outlier_rejection_quantile);
  EXPECT_NE(html.find(cell), std::string::npos) << cell;
  EXPECT_NE(html.find("<td>0.950</td>"), std::string::npos);
  EXPECT_EQ(html.find("left out"), std::string::npos);
}

TEST(WriteReport, FiguresWithoutDataAreLeftOutWithANoteAndStaleFilesRemoved) {
  const fs::path dir = ScratchDir("missing");
  ASSERT_TRUE(WriteReport(testing::Synthetic(), dir).ok());  // a full report first
  ReportData live;  // then only the history, as for a job that stored nothing else
  live.job_id = "job-0008";
  for (int g = 0; g < 3; ++g) live.history.push_back(testing::MakeGeneration(g, 0));
  for (Generation& g : live.history) g.holdout_fitness.reset();
  const Status status = WriteReport(live, dir);
  ASSERT_TRUE(status.ok()) << status.message();
  const std::string html = ReadText(dir / "index.html");
  EXPECT_TRUE(fs::exists(dir / "figures" / "convergence.svg"));
  EXPECT_TRUE(fs::exists(dir / "data" / "convergence.csv"));
  for (const char* figure : {"parameters", "trajectories", "ape", "errors_length", "errors_speed",
                             "sensitivity", "timing"}) {
    EXPECT_FALSE(fs::exists(dir / "figures" / (std::string(figure) + ".svg"))) << figure;
    EXPECT_FALSE(fs::exists(dir / "figures" / (std::string(figure) + ".pdf"))) << figure;
    EXPECT_FALSE(fs::exists(dir / "data" / (std::string(figure) + ".csv"))) << figure;
    EXPECT_NE(html.find("id=\"note-" + std::string(figure) + "\""), std::string::npos) << figure;
  }
  EXPECT_FALSE(fs::exists(dir / "data" / "timing_utilisation.csv"));
  EXPECT_EQ(TextsOf(ReadText(dir / "figures" / "convergence.svg")).count("holdout"), 0u);
  EXPECT_EQ(html.find("holdout fitness"), std::string::npos);  // nor in the caption
  EXPECT_NE(html.find("No per-sequence results are stored."), std::string::npos);
  fs::remove_all(dir);
}

TEST(WriteReport, WithoutGnuplotFailsNamingThePackageAndWritesNothing) {
  const fs::path dir = ScratchDir("nognuplot");
  RenderOptions options;
  options.gnuplot = "galimo-no-such-gnuplot";
  const Status status = WriteReport(testing::Synthetic(), dir, options);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("gnuplot-nox"), std::string::npos) << status.message();
  EXPECT_FALSE(fs::exists(dir));
}

// The size and time of a paper-sized report (50 generations x 50 individuals, two 1100-pose
// trajectories, 5000 task timings on 8 workers). Not a unit test: run it by hand with
//   report_writer_test --gtest_also_run_disabled_tests --gtest_filter='*PaperSized*'
TEST(WriteReport, DISABLED_PaperSizedReport) {
  testing::SyntheticSize size;
  size.generations = 50;
  size.population = 50;
  size.frames = 1100;
  size.sweep_points = 21;
  size.workers = 8;
  const ReportData data = testing::Synthetic(size);
  const fs::path dir = ScratchDir("paper");
  const auto start = std::chrono::steady_clock::now();
  const Status status = WriteReport(data, dir);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(status.ok()) << status.message();
  std::uintmax_t total = 0;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    total += entry.file_size();
    std::printf("%10ju  %s\n", std::uintmax_t(entry.file_size()),
                fs::relative(entry.path(), dir).string().c_str());
  }
  std::printf("total %ju bytes, written in %.2f s\n", total, seconds);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace galimo::report
