#include "worker/frontend/semantic_labels.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace galimo {

void LabelOptions::CheckRelations(options::Check& check) const {
  check.Require(vote_window_px % 2 == 1, "vote_window_px", "must be odd");
  const bool ids_ok = std::all_of(dilated_labels.begin(), dilated_labels.end(),
                                  [](std::uint8_t label) { return label != 255; });
  check.Require(ids_ok, "dilated_labels", "ids must be in [0, 254]");
}
cv::Mat DilateLabels(const cv::Mat& labels, const LabelOptions& options) {
  cv::Mat lut(1, 256, CV_8U, cv::Scalar(0));
  for (const std::uint8_t label : options.dilated_labels) lut.at<std::uint8_t>(label) = label + 1;
  cv::Mat shifted;
  cv::LUT(labels, lut, shifted);
  const int side = 2 * options.dilation_half_kernel_px + 1;
  cv::Mat grown;
  cv::dilate(shifted, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(side, side)));
  // A pixel the dilation reached takes its id, the others keep theirs: one pass over the image.
  cv::Mat out(labels.size(), CV_8U);
  for (int r = 0; r < labels.rows; ++r) {
    const std::uint8_t* g = grown.ptr<std::uint8_t>(r);
    const std::uint8_t* l = labels.ptr<std::uint8_t>(r);
    std::uint8_t* o = out.ptr<std::uint8_t>(r);
    for (int c = 0; c < labels.cols; ++c) o[c] = g[c] > 0 ? g[c] - 1 : l[c];
  }
  return out;
}

std::uint8_t VoteLabel(const cv::Mat& labels, float u, float v, int window_px) {
  const int half = window_px / 2;
  const int col = static_cast<int>(std::lround(u));
  const int row = static_cast<int>(std::lround(v));
  std::array<std::uint8_t, 15 * 15> values{};  // zeroed: a point outside the image votes 0
  int n = 0;
  for (int r = std::max(0, row - half); r <= std::min(labels.rows - 1, row + half); ++r) {
    const std::uint8_t* line = labels.ptr<std::uint8_t>(r);
    for (int c = std::max(0, col - half); c <= std::min(labels.cols - 1, col + half); ++c) {
      values[n++] = line[c];
    }
  }
  // The longest run of equal values in sorted order; the first such run (the smaller id) wins ties.
  std::sort(values.begin(), values.begin() + n);
  std::uint8_t best = values[0];
  int best_count = 0;
  for (int i = 0; i < n;) {
    int j = i;
    while (j < n && values[j] == values[i]) ++j;
    if (j - i > best_count) {
      best = values[i];
      best_count = j - i;
    }
    i = j;
  }
  return best;
}

}  // namespace galimo
