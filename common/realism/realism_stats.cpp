#include "common/realism/realism_stats.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <numeric>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace galimo::realism {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool IsOdd(int v) { return v % 2 == 1; }

// Bin of v in bins of `width` from `low`, values outside going to the end bins.
int ClampedBin(double v, double low, double width, int bins) {
  const double b = std::floor((v - low) / width);
  return static_cast<int>(std::clamp(b, 0.0, static_cast<double>(bins - 1)));
}

double Median(std::vector<double> values) {
  std::erase_if(values, [](double v) { return std::isnan(v); });
  if (values.empty()) return kNaN;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  const double upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + mid));
}

double Mean(const std::vector<double>& values) {
  return std::accumulate(values.begin(), values.end(), 0.0) / values.size();
}

void AddTo(std::vector<double>* sum, const std::vector<double>& counts) {
  if (sum->empty()) sum->assign(counts.size(), 0.0);
  assert(sum->size() == counts.size());
  for (std::size_t i = 0; i < counts.size(); ++i) (*sum)[i] += counts[i];
}

// Sobel derivatives of an 8-bit image in grey levels per pixel (the 3x3 Sobel sums 8 differences).
std::pair<cv::Mat, cv::Mat> Derivatives(const cv::Mat& image) {
  cv::Mat du, dv;
  cv::Sobel(image, du, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(image, dv, CV_32F, 0, 1, 3, 1.0 / 8);
  return {du, dv};
}

// Mean power per log-spaced frequency bin: (mean log10 f, log10 mean power) of each bin that holds
// a frequency of the padded DFT grid.
std::vector<cv::Point2d> RadialPowerProfile(const cv::Mat& spectrum, const RealismOptions& options) {
  const int rows = spectrum.rows, cols = spectrum.cols;
  const double log_low = std::log(options.spectrum_low_cpp);
  const double log_span = std::log(options.spectrum_high_cpp) - log_low;
  std::vector<double> power(options.spectrum_bins, 0.0), log_f(options.spectrum_bins, 0.0);
  std::vector<int> count(options.spectrum_bins, 0);
  for (int y = 0; y < rows; ++y) {
    const double fy = static_cast<double>(y <= rows / 2 ? y : y - rows) / rows;
    const cv::Vec2f* row = spectrum.ptr<cv::Vec2f>(y);
    for (int x = 0; x < cols; ++x) {
      const double fx = static_cast<double>(x <= cols / 2 ? x : x - cols) / cols;
      const double f = std::hypot(fx, fy);
      if (f < options.spectrum_low_cpp || f >= options.spectrum_high_cpp) continue;
      const int bin = std::min(options.spectrum_bins - 1,
                               static_cast<int>((std::log(f) - log_low) / log_span * options.spectrum_bins));
      power[bin] += double(row[x][0]) * row[x][0] + double(row[x][1]) * row[x][1];
      log_f[bin] += std::log10(f);
      ++count[bin];
    }
  }
  std::vector<cv::Point2d> profile;
  for (int b = 0; b < options.spectrum_bins; ++b) {
    if (count[b] == 0 || power[b] <= 0) continue;
    profile.push_back({log_f[b] / count[b], std::log10(power[b] / count[b])});
  }
  return profile;
}

double LeastSquaresSlope(const std::vector<cv::Point2d>& points) {
  if (points.size() < 2) return kNaN;
  double mx = 0, my = 0;
  for (const cv::Point2d& p : points) mx += p.x, my += p.y;
  mx /= points.size();
  my /= points.size();
  double sxy = 0, sxx = 0;
  for (const cv::Point2d& p : points) sxy += (p.x - mx) * (p.y - my), sxx += (p.x - mx) * (p.x - mx);
  return sxy / sxx;
}

// Flat pixels for the noise estimate (NoiseSigma): interior, no saturated pixel in 3x3, and an
// edge strength |Sobel u| + |Sobel v| at most the (1 - noise_edge_share) quantile.
cv::Mat FlatMask(const cv::Mat& image, const RealismOptions& options) {
  const auto [du, dv] = Derivatives(image);
  const cv::Mat edge = cv::abs(du) + cv::abs(dv);
  cv::Mat saturated = (image == 0) | (image == 255);
  cv::dilate(saturated, saturated, cv::Mat::ones(3, 3, CV_8U));
  cv::Mat mask = (saturated == 0);
  mask.row(0).setTo(0);
  mask.row(mask.rows - 1).setTo(0);
  mask.col(0).setTo(0);
  mask.col(mask.cols - 1).setTo(0);
  std::vector<float> strengths;
  for (int v = 0; v < image.rows; ++v) {
    const std::uint8_t* m = mask.ptr<std::uint8_t>(v);
    const float* e = edge.ptr<float>(v);
    for (int u = 0; u < image.cols; ++u) {
      if (m[u]) strengths.push_back(e[u]);
    }
  }
  if (strengths.empty()) return mask;
  const auto kept = static_cast<std::size_t>((1.0 - options.noise_edge_share) * strengths.size());
  const std::size_t k = std::min(strengths.size() - 1, kept);
  std::nth_element(strengths.begin(), strengths.begin() + k, strengths.end());
  return mask & (edge <= strengths[k]);
}

double RelativeDifference(double real, double generated) {
  if (real == generated) return 0.0;
  if (real == 0.0) return kNaN;
  return (generated - real) / std::abs(real);
}

}  // namespace

void RealismOptions::CheckRelations(options::Check& check) const {
  check.Require(spectrum_low_cpp < spectrum_high_cpp, "spectrum_low_cpp", "must be < spectrum_high_cpp")
      .Require(ground_search_low_m < ground_search_high_m, "ground_search_low_m",
               "must be < ground_search_high_m")
      .Require(IsOdd(corner_block_size), "corner_block_size", "must be odd");
}

std::vector<double> GradientHistogram(const cv::Mat& image, const RealismOptions& options) {
  const auto [du, dv] = Derivatives(image);
  cv::Mat magnitude;
  cv::magnitude(du, dv, magnitude);
  std::vector<double> counts(options.gradient_bins, 0.0);
  for (int v = 0; v < magnitude.rows; ++v) {
    const float* m = magnitude.ptr<float>(v);
    for (int u = 0; u < magnitude.cols; ++u) {
      ++counts[ClampedBin(m[u], 0.0, options.gradient_bin_width, options.gradient_bins)];
    }
  }
  return counts;
}

double PowerSpectrumSlope(const cv::Mat& image, const RealismOptions& options) {
  cv::Mat f;
  image.convertTo(f, CV_32F);
  f -= cv::mean(f)[0];
  cv::Mat window;
  cv::createHanningWindow(window, f.size(), CV_32F);  // against the edges' 1/f^2 leakage
  f = f.mul(window);
  cv::Mat padded;
  cv::copyMakeBorder(f, padded, 0, cv::getOptimalDFTSize(f.rows) - f.rows, 0,
                     cv::getOptimalDFTSize(f.cols) - f.cols, cv::BORDER_CONSTANT, 0);
  cv::Mat spectrum;
  cv::dft(padded, spectrum, cv::DFT_COMPLEX_OUTPUT);
  return LeastSquaresSlope(RadialPowerProfile(spectrum, options));
}

double NoiseSigma(const cv::Mat& image, const RealismOptions& options) {
  const cv::Mat mask = FlatMask(image, options);
  const cv::Mat kernel = (cv::Mat_<float>(3, 3) << 1, -2, 1, -2, 4, -2, 1, -2, 1);
  cv::Mat response;
  cv::filter2D(image, response, CV_32F, kernel);
  const int n = cv::countNonZero(mask);
  if (n == 0) return kNaN;
  // The kernel's coefficients square-sum to 36: its response to white noise has sigma 6 sigma,
  // and E|X| = sigma_X sqrt(2 / pi) for Gaussian X (Immerkaer 1996, eq. 4).
  const double mean_abs = cv::mean(cv::abs(response), mask)[0];
  return std::sqrt(std::numbers::pi / 2) * mean_abs / 6;
}

std::int64_t SaturatedPixels(const cv::Mat& image) {
  return cv::countNonZero(image == 0) + cv::countNonZero(image == 255);
}

std::vector<int> CornersPerCell(const cv::Mat& image, const RealismOptions& options) {
  std::vector<int> cells(options.grid_cols * options.grid_rows, 0);
  const int b = options.corner_border_px;
  if (image.cols <= 2 * b || image.rows <= 2 * b) return cells;
  cv::Mat mask = cv::Mat::zeros(image.size(), CV_8U);
  mask(cv::Rect(b, b, image.cols - 2 * b, image.rows - 2 * b)).setTo(255);
  // goodFeaturesToTrack thresholds at quality x the strongest response in the mask; choosing the
  // quality so gives the frontend's absolute threshold instead.
  cv::Mat response;
  cv::cornerMinEigenVal(image, response, options.corner_block_size, 3);
  double strongest = 0;
  cv::minMaxLoc(response, nullptr, &strongest, nullptr, nullptr, mask);
  if (strongest <= options.min_corner_response) return cells;
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(image, corners, 0, options.min_corner_response / strongest,
                          options.corner_min_distance_px, mask, options.corner_block_size);
  for (const cv::Point2f& c : corners) {
    const int col = std::min(options.grid_cols - 1, static_cast<int>(c.x * options.grid_cols / image.cols));
    const int row = std::min(options.grid_rows - 1, static_cast<int>(c.y * options.grid_rows / image.rows));
    ++cells[row * options.grid_cols + col];
  }
  return cells;
}

double GroundHeight(const LidarScan& scan, const RealismOptions& options) {
  const double low = options.ground_search_low_m, bin = options.ground_search_bin_m;
  const int bins = std::max(1, static_cast<int>(std::ceil((options.ground_search_high_m - low) / bin)));
  std::vector<int> counts(bins, 0);
  for (const LidarPoint& p : scan) {
    if (p.z < low || p.z > options.ground_search_high_m) continue;
    ++counts[ClampedBin(p.z, low, bin, bins)];
  }
  const auto fullest = std::max_element(counts.begin(), counts.end());
  if (*fullest == 0) return kNaN;
  return low + (static_cast<double>(fullest - counts.begin()) + 0.5) * bin;
}

std::int64_t GroundPoints(const LidarScan& scan, double ground_height_m, const RealismOptions& options) {
  if (std::isnan(ground_height_m)) return 0;
  return std::count_if(scan.begin(), scan.end(), [&](const LidarPoint& p) {
    return std::abs(p.z - ground_height_m) <= options.ground_band_m;
  });
}

double HellingerDistance(const std::vector<double>& p, const std::vector<double>& q) {
  assert(p.size() == q.size());
  const double sum_p = std::accumulate(p.begin(), p.end(), 0.0);
  const double sum_q = std::accumulate(q.begin(), q.end(), 0.0);
  assert(sum_p > 0 && sum_q > 0);
  // 1 - sum sqrt(p q) = 1/2 sum (sqrt p - sqrt q)^2; the second form is exactly 0 for equal
  // shapes, where the first loses half its digits to cancellation.
  double sum_squares = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double d = std::sqrt(p[i] / sum_p) - std::sqrt(q[i] / sum_q);
    sum_squares += d * d;
  }
  return std::sqrt(0.5 * sum_squares);
}

ImageFrameStats AnalyseImage(const cv::Mat& image, const RealismOptions& options) {
  assert(image.type() == CV_8UC1 && image.rows >= 8 && image.cols >= 8);
  ImageFrameStats s;
  s.gradient_histogram = GradientHistogram(image, options);
  const auto [du, dv] = Derivatives(image);
  cv::Mat magnitude;
  cv::magnitude(du, dv, magnitude);
  s.gradient_mean = cv::mean(magnitude)[0];
  s.spectrum_slope = PowerSpectrumSlope(image, options);
  s.noise_sigma = NoiseSigma(image, options);
  s.saturated = SaturatedPixels(image);
  s.pixels = static_cast<std::int64_t>(image.total());
  s.corners_per_cell = CornersPerCell(image, options);
  return s;
}

ImageStats SummariseImages(const std::vector<ImageFrameStats>& frames) {
  assert(!frames.empty());
  ImageStats s;
  s.frames = static_cast<int>(frames.size());
  std::vector<double> gradient_means, slopes, sigmas;
  std::int64_t saturated = 0, pixels = 0;
  s.corners_per_cell.assign(frames[0].corners_per_cell.size(), 0.0);
  for (const ImageFrameStats& f : frames) {
    AddTo(&s.gradient_histogram, f.gradient_histogram);
    gradient_means.push_back(f.gradient_mean);
    slopes.push_back(f.spectrum_slope);
    sigmas.push_back(f.noise_sigma);
    saturated += f.saturated;
    pixels += f.pixels;
    for (std::size_t c = 0; c < f.corners_per_cell.size(); ++c) {
      s.corners_per_cell[c] += double(f.corners_per_cell[c]) / frames.size();
    }
  }
  s.gradient_mean = Mean(gradient_means);
  s.spectrum_slope = Mean(slopes);
  s.noise_sigma = Median(sigmas);
  s.saturated_share = double(saturated) / pixels;
  const std::vector<double>& cells = s.corners_per_cell;
  s.corners_mean = Mean(cells);
  double variance = 0;
  for (const double c : cells) variance += (c - s.corners_mean) * (c - s.corners_mean) / cells.size();
  s.corners_cv = s.corners_mean > 0 ? std::sqrt(variance) / s.corners_mean : 0.0;
  s.corners_min = *std::min_element(cells.begin(), cells.end());
  s.corners_max = *std::max_element(cells.begin(), cells.end());
  return s;
}

ScanFrameStats AnalyseScan(const LidarScan& scan, const RealismOptions& options) {
  ScanFrameStats s;
  s.range_histogram.assign(options.range_bins, 0.0);
  s.height_histogram.assign(options.height_bins, 0.0);
  std::vector<double> ranges, heights;
  ranges.reserve(scan.size());
  heights.reserve(scan.size());
  for (const LidarPoint& p : scan) {
    const double range = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    ranges.push_back(range);
    heights.push_back(p.z);
    ++s.range_histogram[ClampedBin(range, 0.0, options.range_bin_m, options.range_bins)];
    ++s.height_histogram[ClampedBin(p.z, options.height_low_m, options.height_bin_m, options.height_bins)];
  }
  s.range_median_m = Median(std::move(ranges));
  s.height_median_m = Median(std::move(heights));
  s.ground_height_m = GroundHeight(scan, options);
  s.ground_points = GroundPoints(scan, s.ground_height_m, options);
  s.points = static_cast<std::int64_t>(scan.size());
  return s;
}

ScanStats SummariseScans(const std::vector<ScanFrameStats>& scans) {
  assert(!scans.empty());
  ScanStats s;
  s.scans = static_cast<int>(scans.size());
  std::vector<double> range_medians, height_medians, ground_heights;
  std::int64_t ground = 0, points = 0;
  for (const ScanFrameStats& f : scans) {
    AddTo(&s.range_histogram, f.range_histogram);
    AddTo(&s.height_histogram, f.height_histogram);
    range_medians.push_back(f.range_median_m);
    height_medians.push_back(f.height_median_m);
    ground_heights.push_back(f.ground_height_m);
    ground += f.ground_points;
    points += f.points;
  }
  assert(points > 0);
  s.range_median_m = Median(range_medians);
  s.height_median_m = Median(height_medians);
  s.ground_height_m = Median(ground_heights);
  s.ground_share = double(ground) / points;
  s.points_per_scan = double(points) / scans.size();
  return s;
}

Figure ValueFigure(std::string name, double real, double generated) {
  Figure f;
  f.name = std::move(name);
  f.real = real;
  f.generated = generated;
  f.relative_difference = RelativeDifference(real, generated);
  return f;
}

Figure DistanceFigure(std::string name, double distance) {
  Figure f;
  f.name = std::move(name);
  f.distance = distance;
  f.is_distance = true;
  return f;
}

std::vector<Figure> CompareImages(const ImageStats& real, const ImageStats& generated) {
  return {
      DistanceFigure("image.gradient_histogram_hellinger",
                     HellingerDistance(real.gradient_histogram, generated.gradient_histogram)),
      ValueFigure("image.gradient_mean_dn_per_px", real.gradient_mean, generated.gradient_mean),
      ValueFigure("image.power_spectrum_slope", real.spectrum_slope, generated.spectrum_slope),
      ValueFigure("image.noise_sigma_dn", real.noise_sigma, generated.noise_sigma),
      ValueFigure("image.saturated_share", real.saturated_share, generated.saturated_share),
      ValueFigure("image.corners_per_cell_mean", real.corners_mean, generated.corners_mean),
      ValueFigure("image.corners_per_cell_cv", real.corners_cv, generated.corners_cv),
      ValueFigure("image.corners_per_cell_min", real.corners_min, generated.corners_min),
      ValueFigure("image.corners_per_cell_max", real.corners_max, generated.corners_max),
  };
}

std::vector<Figure> CompareScans(const ScanStats& real, const ScanStats& generated) {
  return {
      DistanceFigure("lidar.range_histogram_hellinger",
                     HellingerDistance(real.range_histogram, generated.range_histogram)),
      ValueFigure("lidar.range_median_m", real.range_median_m, generated.range_median_m),
      DistanceFigure("lidar.height_histogram_hellinger",
                     HellingerDistance(real.height_histogram, generated.height_histogram)),
      ValueFigure("lidar.height_median_m", real.height_median_m, generated.height_median_m),
      ValueFigure("lidar.ground_height_m", real.ground_height_m, generated.ground_height_m),
      ValueFigure("lidar.ground_share", real.ground_share, generated.ground_share),
      ValueFigure("lidar.points_per_scan", real.points_per_scan, generated.points_per_scan),
  };
}

}  // namespace galimo::realism
