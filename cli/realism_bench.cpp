// `galimo bench realism`: how far generated KITTI-format data is from the real KITTI fixture, in
// image, LIDAR and frontend figures (docs/design.md, "Realism figures").

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "common/kitti/kitti_dataset.hpp"
#include "common/realism/realism_stats.hpp"
#include "worker/frontend/frontend_pipeline.hpp"
#include "worker/frontend/frontend_stats.hpp"

namespace galimo::cli {
namespace {

using realism::Figure;

// Real frames wanted for steady figures (16 scans, as the realism issue asked); fewer are noted.
constexpr int kWantedRealFrames = 16;

struct RealismBenchOptions {
  std::string real = GALIMO_DEFAULT_BENCH_DATASET;
  std::string real_sequence = "00";
  std::string generated;
  std::string generated_sequence = "00";
  int frames = 0;  // per dataset for the image and LIDAR figures, 0 = all
  bool json = false;
};

struct DatasetFigures {
  int frames_in_dataset = 0;
  int frames_used = 0;
  realism::ImageStats images;
  realism::ScanStats scans;
};

StatusOr<DatasetFigures> AnalyseDataset(const KittiSequence& sequence, int max_frames,
                                        const realism::RealismOptions& options) {
  DatasetFigures out;
  out.frames_in_dataset = sequence.num_frames();
  out.frames_used = max_frames > 0 ? std::min(max_frames, out.frames_in_dataset) : out.frames_in_dataset;
  std::vector<realism::ImageFrameStats> images;
  std::vector<realism::ScanFrameStats> scans;
  std::int64_t points = 0;
  for (int k = 0; k < out.frames_used; ++k) {
    StatusOr<cv::Mat> image = sequence.LoadImage(k);
    if (!image.ok()) return image.status();
    StatusOr<LidarScan> scan = sequence.LoadScan(k);
    if (!scan.ok()) return scan.status();
    images.push_back(realism::AnalyseImage(*image, options));
    scans.push_back(realism::AnalyseScan(*scan, options));
    points += scan->size();
  }
  if (out.frames_used == 0 || points == 0) {
    return Status::Error(sequence.directory().string() + ": no frames with LIDAR points");
  }
  out.images = realism::SummariseImages(images);
  out.scans = realism::SummariseScans(scans);
  return out;
}

// Our frontend (default options, no labels: they change no track or depth) on the first frames.
StatusOr<FrontendStats> FrontendOnFirstFrames(const KittiSequence& sequence, int frames) {
  FrontendPipeline pipeline(FrontendOptions{}, sequence.calibration().intrinsics(),
                            sequence.calibration().T_cam0_velo);
  for (int k = 0; k < frames; ++k) {
    StatusOr<cv::Mat> image = sequence.LoadImage(k);
    if (!image.ok()) return image.status();
    StatusOr<LidarScan> scan = sequence.LoadScan(k);
    if (!scan.ok()) return scan.status();
    pipeline.AddFrame(*image, *scan, cv::Mat(), sequence.times()[k]);
  }
  return ComputeFrontendStats(pipeline.TakeResult());
}

std::vector<Figure> FrontendFigures(const FrontendStats& real, const FrontendStats& generated) {
  return {
      realism::ValueFigure("frontend.tracks_per_frame", real.tracks_mean, generated.tracks_mean),
      realism::ValueFigure("frontend.share_with_depth", real.share_depth_object + real.share_depth_ground,
                           generated.share_depth_object + generated.share_depth_ground),
      realism::ValueFigure("frontend.median_track_length", real.length_median, generated.length_median),
      realism::ValueFigure("frontend.mean_track_length", real.length_mean, generated.length_mean),
  };
}

nlohmann::json CellRows(const std::vector<double>& cells, int cols) {
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t i = 0; i < cells.size(); i += cols) {
    rows.push_back(std::vector<double>(cells.begin() + i, cells.begin() + std::min(cells.size(), i + cols)));
  }
  return rows;
}

nlohmann::json DatasetJson(const std::string& root, const std::string& sequence, const DatasetFigures& d,
                           const realism::RealismOptions& options) {
  return {{"dataset", std::filesystem::path(root).lexically_normal().string()},
          {"sequence", sequence},
          {"frames_in_dataset", d.frames_in_dataset},
          {"frames_used", d.frames_used},
          // Mean corners of each cell of the grid, by rows top to bottom: where the corners lie.
          {"corners_per_cell", CellRows(d.images.corners_per_cell, options.grid_cols)}};
}

nlohmann::json FigureJson(const Figure& f) {
  if (f.is_distance) return {{"name", f.name}, {"distance", f.distance}};  // NaN prints as null
  return {{"name", f.name}, {"real", f.real}, {"generated", f.generated},
          {"relative_difference", f.relative_difference}};
}

std::string Number(double v) {
  if (std::isnan(v)) return "n/a";
  char text[32];
  std::snprintf(text, sizeof(text), "%.4g", v);
  return text;
}

void PrintTable(const nlohmann::json& out, const std::vector<Figure>& figures) {
  for (const char* side : {"real", "generated"}) {
    const nlohmann::json& d = out[side];
    std::printf("%-10s %s sequence %s: %d of %d frames\n", side, d["dataset"].get<std::string>().c_str(),
                d["sequence"].get<std::string>().c_str(), d["frames_used"].get<int>(),
                d["frames_in_dataset"].get<int>());
  }
  for (const nlohmann::json& note : out["notes"]) std::printf("note: %s\n", note.get<std::string>().c_str());
  std::printf("\n%-38s %12s %12s %12s\n", "figure", "real", "generated", "rel. diff");
  for (const Figure& f : figures) {
    if (f.is_distance) {
      std::printf("%-38s %12s %12s %12s  (distance)\n", f.name.c_str(), "-", "-", Number(f.distance).c_str());
    } else {
      std::printf("%-38s %12s %12s %12s\n", f.name.c_str(), Number(f.real).c_str(),
                  Number(f.generated).c_str(), Number(f.relative_difference).c_str());
    }
  }
}

std::vector<std::string> Notes(const DatasetFigures& real, int frontend_frames) {
  std::vector<std::string> notes;
  if (real.frames_used < kWantedRealFrames) {
    notes.push_back("the real figures rest on " + std::to_string(real.frames_used) +
                    " frames (the real dataset holds " + std::to_string(real.frames_in_dataset) + "); " +
                    std::to_string(kWantedRealFrames) + " or more are wanted, figures over fewer are noisy");
  }
  notes.push_back("frontend figures over the first " + std::to_string(frontend_frames) +
                  " frames of each dataset (the shorter one's length), so track lengths compare");
  return notes;
}

nlohmann::json ReportJson(const RealismBenchOptions& opt, const realism::RealismOptions& options,
                          const DatasetFigures& real, const DatasetFigures& generated, int frontend_frames,
                          const std::vector<Figure>& figures) {
  nlohmann::json out;
  out["real"] = DatasetJson(opt.real, opt.real_sequence, real, options);
  out["generated"] = DatasetJson(opt.generated, opt.generated_sequence, generated, options);
  out["frontend_frames"] = frontend_frames;
  out["notes"] = Notes(real, frontend_frames);
  out["figures"] = nlohmann::json::array();
  for (const Figure& f : figures) out["figures"].push_back(FigureJson(f));
  return out;
}

int RunRealismBench(const RealismBenchOptions& opt) {
  if (opt.frames < 0) return Fail("bench realism", "--frames: must be >= 0 (0 = all)", kExitUsage);
  const realism::RealismOptions options;
  if (std::string why; !options.IsValid(&why)) return Fail("bench realism", why);
  cv::setNumThreads(1);  // the machine's cores belong to others too; the figures do not depend on it
  StatusOr<KittiSequence> real = KittiSequence::Open(opt.real, opt.real_sequence);
  if (!real.ok()) return Fail("bench realism", "--real: " + real.message());
  StatusOr<KittiSequence> generated = KittiSequence::Open(opt.generated, opt.generated_sequence);
  if (!generated.ok()) return Fail("bench realism", "--generated: " + generated.message());
  StatusOr<DatasetFigures> real_figures = AnalyseDataset(*real, opt.frames, options);
  if (!real_figures.ok()) return Fail("bench realism", real_figures.message());
  StatusOr<DatasetFigures> generated_figures = AnalyseDataset(*generated, opt.frames, options);
  if (!generated_figures.ok()) return Fail("bench realism", generated_figures.message());
  const int frontend_frames = std::min(real_figures->frames_used, generated_figures->frames_used);
  StatusOr<FrontendStats> real_tracks = FrontendOnFirstFrames(*real, frontend_frames);
  if (!real_tracks.ok()) return Fail("bench realism", real_tracks.message());
  StatusOr<FrontendStats> generated_tracks = FrontendOnFirstFrames(*generated, frontend_frames);
  if (!generated_tracks.ok()) return Fail("bench realism", generated_tracks.message());

  std::vector<Figure> figures = realism::CompareImages(real_figures->images, generated_figures->images);
  for (std::vector<Figure> more : {realism::CompareScans(real_figures->scans, generated_figures->scans),
                                   FrontendFigures(*real_tracks, *generated_tracks)}) {
    figures.insert(figures.end(), more.begin(), more.end());
  }
  const nlohmann::json out = ReportJson(opt, options, *real_figures, *generated_figures, frontend_frames, figures);
  if (opt.json) {
    PrintJson(out);
  } else {
    PrintTable(out, figures);
  }
  return kExitOk;
}

// A default of RealismOptions as --help prints it (shortest form: 0.1, 0.0003, 64).
std::string Shown(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

// What --help says each figure is, with the defaults of RealismOptions (docs/design.md, "Realism
// figures", has the reasons).
std::string FigureHelp() {
  const realism::RealismOptions o;
  const double range_end_m = o.range_bin_m * o.range_bins;
  const double height_end_m = o.height_low_m + o.height_bin_m * o.height_bins;
  return "Figures (image and LIDAR ones over all used frames of each dataset):\n"
         "  image.gradient_histogram_hellinger  Hellinger distance sqrt(1 - sum sqrt(p q)) of the two\n"
         "      normalised histograms of the Sobel gradient magnitude [grey levels/px], " +
         std::to_string(o.gradient_bins) + " bins of " + Shown(o.gradient_bin_width) +
         " from 0\n"
         "      (the last open-ended); 0 = same shape, 1 = disjoint.\n"
         "  image.gradient_mean_dn_per_px  mean of that gradient magnitude.\n"
         "  image.power_spectrum_slope  slope of log10 power against log10 frequency, radially averaged\n"
         "      over " + std::to_string(o.spectrum_bins) + " log-spaced bins in [" +
         Shown(o.spectrum_low_cpp) + ", " + Shown(o.spectrum_high_cpp) +
         ") cycles/px, of the mean-free image under a Hann\n"
         "      window, least squares, mean over frames (amplitude ~ 1/f^a gives -2a).\n"
         "  image.noise_sigma_dn  sensor noise sigma [grey levels], Immerkaer 1996 (sqrt(pi/2)/6 mean\n"
         "      |Laplacian-type 3x3 mask|) over flat pixels: not saturated in 3x3, not among the " +
         Shown(100 * o.noise_edge_share) + " % with\n"
         "      the largest |Sobel u| + |Sobel v| (Tai & Yang 2008); median over frames.\n"
         "  image.saturated_share  pixels at 0 or 255 / all pixels.\n"
         "  image.corners_per_cell_{mean,cv,min,max}  Shi-Tomasi corners (goodFeaturesToTrack with the\n"
         "      frontend's block " + std::to_string(o.corner_block_size) + ", min eigenvalue " +
         Shown(o.min_corner_response) + " absolute, " + Shown(o.corner_min_distance_px) + " px apart, " +
         std::to_string(o.corner_border_px) + " px from the border) per\n"
         "      cell of an " + std::to_string(o.grid_cols) + " x " + std::to_string(o.grid_rows) +
         " grid, averaged over frames; mean over cells, coefficient of variation\n"
         "      (std / mean) across cells, fewest and most of a cell.\n"
         "  lidar.range_histogram_hellinger  Hellinger distance of the range histograms (" +
         Shown(o.range_bin_m) + " m bins, 0-" + Shown(range_end_m) +
         " m,\n"
         "      the last open-ended); lidar.range_median_m: median over scans of the scan's median range.\n"
         "  lidar.height_histogram_hellinger  the same for Velodyne z (" + Shown(o.height_bin_m) +
         " m bins, " + Shown(o.height_low_m) + " to " + Shown(height_end_m) +
         " m, the end bins\n"
         "      open); lidar.height_median_m: median over scans of the scan's median z.\n"
         "  lidar.ground_height_m  per scan the centre of the fullest " + Shown(o.ground_search_bin_m) +
         " m bin of z in [" + Shown(o.ground_search_low_m) + ", " + Shown(o.ground_search_high_m) +
         "] m\n"
         "      (the frontend's ground band); median over scans.\n"
         "  lidar.ground_share  points within " + Shown(o.ground_band_m) +
         " m of their scan's ground height / all points.\n"
         "  lidar.points_per_scan  mean.\n"
         "  frontend.{tracks_per_frame,share_with_depth,median_track_length,mean_track_length}  our\n"
         "      frontend (default options, no labels) over the first N frames of each dataset, N the shorter\n"
         "      one's used frames: observations per frame (frames 1..), share of observations with LIDAR\n"
         "      depth (object or ground), median and mean observations per track.\n"
         "Relative difference: (generated - real) / |real|, 0 when both are 0, n/a (JSON null) when only\n"
         "real is 0. Against itself every difference and distance is 0.";
}

}  // namespace

void AddRealismBench(CLI::App& bench, int& exit_code) {
  auto opt = std::make_shared<RealismBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "realism",
      "Generated KITTI-format data against real KITTI: image, LIDAR and frontend figures side by "
      "side (real, generated, relative difference)");
  cmd->add_option("--real", opt->real, "real KITTI dataset root")->capture_default_str();
  cmd->add_option("--real-sequence", opt->real_sequence, "its sequence")->capture_default_str();
  cmd->add_option("--generated", opt->generated, "generated dataset root (`galimo synth --out`)")
      ->required();
  cmd->add_option("--generated-sequence", opt->generated_sequence, "its sequence")->capture_default_str();
  cmd->add_option("--frames", opt->frames,
                  "frames of each dataset for the image and LIDAR figures, from frame 0 (0 = all)")
      ->capture_default_str();
  cmd->add_flag("--json", opt->json,
                "print JSON (real and generated: dataset, frames, corners_per_cell as rows of the "
                "grid; frontend_frames, notes, figures: name with real, generated, "
                "relative_difference or with distance)");
  cmd->footer(FigureHelp());
  cmd->callback([opt, &exit_code] { exit_code = RunRealismBench(*opt); });
}

}  // namespace galimo::cli
