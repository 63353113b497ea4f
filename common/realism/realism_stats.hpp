#pragma once
// How real a KITTI-format sequence looks: image and LIDAR statistics of one dataset, and their
// comparison with another (pure: images and scans in, numbers out). `galimo bench realism` feeds
// it a real and a generated sequence (docs/design.md, "Realism figures", defines every figure).
//
// Each statistic is computed per frame (AnalyseImage, AnalyseScan, so a caller can stream frames)
// and then pooled over the frames (SummariseImages, SummariseScans). Images are 8-bit grey, scans
// are in the Velodyne frame (x forward, y left, z up, origin at the sensor).

#include <cstdint>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "common/options.hpp"
#include "common/sensors.hpp"

namespace galimo::realism {

struct RealismOptions {
  // Images.
  double gradient_bin_width = 2.0;   // gradient-magnitude histogram bin [grey levels/px], > 0
  int gradient_bins = 64;            // bins from 0; larger magnitudes fall in the last, 2..1024
  double spectrum_low_cpp = 1.0 / 64;  // lowest frequency of the slope fit [cycles/px], > 0
  double spectrum_high_cpp = 0.25;   // highest frequency of the slope fit [cycles/px], (low, 0.5]
  int spectrum_bins = 12;            // log-spaced frequency bins of the fit, 2..100
  double noise_edge_share = 0.1;     // share of pixels, largest gradient first, left out as edges, [0, 0.9]
  int grid_cols = 8;                 // corner grid columns, 1..64
  int grid_rows = 4;                 // corner grid rows, 1..64
  int corner_block_size = 3;         // Shi-Tomasi averaging window [px] (the frontend's), odd, 3..7
  double min_corner_response = 3e-4;  // Shi-Tomasi min eigenvalue, OpenCV-normalised (the frontend's), > 0
  double corner_min_distance_px = 15;  // between two corners [px] (the frontend's grid cell), >= 1
  int corner_border_px = 10;         // no corner closer to the image border [px] (the frontend's), 0..100
  // LIDAR.
  double range_bin_m = 2.0;          // range histogram bin [m], > 0
  int range_bins = 60;               // bins from 0 m; farther points fall in the last, 2..1024
  double height_low_m = -3.0;        // height histogram start (Velodyne z) [m]
  double height_bin_m = 0.1;         // height histogram bin [m], > 0
  int height_bins = 60;              // bins from height_low_m; points outside fall in the end bins, 2..1024
  double ground_search_low_m = -3.5;   // ground height searched in [low, high] (Velodyne z) [m]
  double ground_search_high_m = -1.0;  // (the frontend's ground band, docs/design.md "Depth")
  double ground_search_bin_m = 0.1;  // the ground height is the fullest bin of this size [m], > 0
  double ground_band_m = 0.2;        // a ground point lies within this of the ground height [m], > 0

  static constexpr auto Fields() {
    using O = RealismOptions;
    using options::Field;
    return std::tuple{
        Field{"gradient_bin_width", &O::gradient_bin_width, options::Above(0)},
        Field{"gradient_bins", &O::gradient_bins, options::Closed(2, 1024)},
        Field{"spectrum_low_cpp", &O::spectrum_low_cpp, options::Above(0)},
        Field{"spectrum_high_cpp", &O::spectrum_high_cpp, options::LeftOpen(0, 0.5)},
        Field{"spectrum_bins", &O::spectrum_bins, options::Closed(2, 100)},
        Field{"noise_edge_share", &O::noise_edge_share, options::Closed(0, 0.9)},
        Field{"grid_cols", &O::grid_cols, options::Closed(1, 64)},
        Field{"grid_rows", &O::grid_rows, options::Closed(1, 64)},
        Field{"corner_block_size", &O::corner_block_size, options::Closed(3, 7)},
        Field{"min_corner_response", &O::min_corner_response, options::Above(0)},
        Field{"corner_min_distance_px", &O::corner_min_distance_px, options::AtLeast(1)},
        Field{"corner_border_px", &O::corner_border_px, options::Closed(0, 100)},
        Field{"range_bin_m", &O::range_bin_m, options::Above(0)},
        Field{"range_bins", &O::range_bins, options::Closed(2, 1024)},
        Field{"height_low_m", &O::height_low_m},
        Field{"height_bin_m", &O::height_bin_m, options::Above(0)},
        Field{"height_bins", &O::height_bins, options::Closed(2, 1024)},
        Field{"ground_search_low_m", &O::ground_search_low_m},
        Field{"ground_search_high_m", &O::ground_search_high_m},
        Field{"ground_search_bin_m", &O::ground_search_bin_m, options::Above(0)},
        Field{"ground_band_m", &O::ground_band_m, options::Above(0)},
    };
  }
  // The fit band is ordered, the ground search interval too, the block size is odd.
  void CheckRelations(options::Check& check) const;
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// ---- Single estimators (each documented in docs/design.md, "Realism figures") ----
// Preconditions for images: 8-bit single channel, at least 8 x 8 pixels.

// Counts of the Sobel gradient magnitude |(d/du, d/dv)| [grey levels/px] (3x3 Sobel / 8) in bins
// of gradient_bin_width from 0, the last bin open-ended; one count per pixel.
std::vector<double> GradientHistogram(const cv::Mat& image, const RealismOptions& options);

// Slope of log10 radially averaged power against log10 frequency, least squares over
// spectrum_bins log-spaced bins in [spectrum_low_cpp, spectrum_high_cpp) cycles/px, of the
// mean-free image under a Hann window. An image whose amplitude falls as 1/f^a has slope -2a.
double PowerSpectrumSlope(const cv::Mat& image, const RealismOptions& options);

// Sensor noise sigma [grey levels] (Immerkaer, "Fast Noise Variance Estimation", CVIU 1996:
// sqrt(pi/2) / 6 times the mean |image * [1 -2 1; -2 4 -2; 1 -2 1]|) over flat pixels: interior,
// no saturated pixel in their 3x3 neighbourhood, and not among the noise_edge_share of pixels
// with the largest |Sobel u| + |Sobel v| (Tai & Yang, "A fast method for image noise estimation
// using Laplacian operator and adaptive edge detection", ISCCSP 2008). NaN without flat pixels.
double NoiseSigma(const cv::Mat& image, const RealismOptions& options);

// Pixels at 0 or 255.
std::int64_t SaturatedPixels(const cv::Mat& image);

// Shi-Tomasi corners (cv::goodFeaturesToTrack: min eigenvalue with corner_block_size, 3x3
// non-maximum suppression, corner_min_distance_px between corners, strongest first) whose
// response exceeds min_corner_response (absolute, as the frontend's detector), at least
// corner_border_px inside the image, counted per cell of a grid_cols x grid_rows grid over the
// whole image; row-major (cell = row * grid_cols + col).
std::vector<int> CornersPerCell(const cv::Mat& image, const RealismOptions& options);

// Ground height of a scan [m, Velodyne z]: the centre of the fullest ground_search_bin_m bin of
// point heights in [ground_search_low_m, ground_search_high_m]; NaN when no point lies there.
double GroundHeight(const LidarScan& scan, const RealismOptions& options);

// Points within ground_band_m of the ground height (none when it is NaN).
std::int64_t GroundPoints(const LidarScan& scan, double ground_height_m, const RealismOptions& options);

// Hellinger distance sqrt(1 - sum_i sqrt(p_i q_i)) of two histograms normalised to sum 1: 0 for
// equal shapes, 1 for disjoint support. Precondition: same size, non-negative, each sum > 0.
double HellingerDistance(const std::vector<double>& p, const std::vector<double>& q);

// ---- Per frame and pooled ----

struct ImageFrameStats {
  std::vector<double> gradient_histogram;  // counts (GradientHistogram)
  double gradient_mean = 0;                // mean gradient magnitude [grey levels/px]
  double spectrum_slope = 0;               // PowerSpectrumSlope
  double noise_sigma = 0;                  // NoiseSigma [grey levels], may be NaN
  std::int64_t saturated = 0;              // SaturatedPixels
  std::int64_t pixels = 0;
  std::vector<int> corners_per_cell;       // CornersPerCell
};
ImageFrameStats AnalyseImage(const cv::Mat& image, const RealismOptions& options);

struct ImageStats {
  int frames = 0;
  std::vector<double> gradient_histogram;  // counts summed over frames
  double gradient_mean = 0;                // mean over frames [grey levels/px]
  double spectrum_slope = 0;               // mean over frames
  double noise_sigma = 0;                  // median over frames with a value [grey levels]
  double saturated_share = 0;              // saturated pixels / all pixels
  std::vector<double> corners_per_cell;    // mean over frames, row-major
  double corners_mean = 0;                 // mean over cells of corners_per_cell
  double corners_cv = 0;                   // their standard deviation / mean (0 when the mean is)
  double corners_min = 0;                  // fewest of a cell
  double corners_max = 0;                  // most of a cell
};
// Precondition: at least one frame, all from one AnalyseImage options.
ImageStats SummariseImages(const std::vector<ImageFrameStats>& frames);

struct ScanFrameStats {
  std::vector<double> range_histogram;   // counts of sqrt(x^2 + y^2 + z^2)
  std::vector<double> height_histogram;  // counts of z
  double range_median_m = 0;             // NaN for an empty scan
  double height_median_m = 0;            // NaN for an empty scan
  double ground_height_m = 0;            // GroundHeight, may be NaN
  std::int64_t ground_points = 0;        // GroundPoints
  std::int64_t points = 0;
};
ScanFrameStats AnalyseScan(const LidarScan& scan, const RealismOptions& options);

struct ScanStats {
  int scans = 0;
  std::vector<double> range_histogram;   // counts summed over scans
  std::vector<double> height_histogram;
  double range_median_m = 0;             // median over scans of the per-scan median
  double height_median_m = 0;
  double ground_height_m = 0;            // median over scans with a ground height
  double ground_share = 0;               // ground points / all points
  double points_per_scan = 0;            // mean
};
// Precondition: at least one scan with points.
ScanStats SummariseScans(const std::vector<ScanFrameStats>& scans);

// ---- Comparison ----

// One line of the comparison. A value figure has both values and their relative difference
// (generated - real) / |real| (0 when both are 0, NaN when only real is); a distance figure
// compares two histograms and has only the distance (real and generated NaN).
struct Figure {
  std::string name;  // e.g. "image.noise_sigma_dn": group, then quantity and unit
  double real = std::numeric_limits<double>::quiet_NaN();
  double generated = std::numeric_limits<double>::quiet_NaN();
  double relative_difference = std::numeric_limits<double>::quiet_NaN();  // value figures
  double distance = std::numeric_limits<double>::quiet_NaN();             // distance figures
  bool is_distance = false;
};
Figure ValueFigure(std::string name, double real, double generated);
Figure DistanceFigure(std::string name, double distance);

// Every image figure, then every LIDAR figure (names "image.*", "lidar.*").
std::vector<Figure> CompareImages(const ImageStats& real, const ImageStats& generated);
std::vector<Figure> CompareScans(const ScanStats& real, const ScanStats& generated);

}  // namespace galimo::realism
