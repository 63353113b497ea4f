#pragma once
// Semantic label of a track observation (pure: cv::Mat in, values out; docs/design.md,
// "Labels").
//
// The original dilates every dynamic/invalid class by 8 px (17x17 rectangle, classes painted in
// ascending id order, so the largest id wins where dilated areas overlap), then takes the most
// frequent label in a window at the track's newest observation. Its 3x3 window was a 2x2 one by
// accident; we use a true centred window. Ties go to the smaller label id (the original left them
// to unordered_map order).

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "common/options.hpp"

namespace galimo {

struct LabelOptions {
  int dilation_half_kernel_px = 8;  // dynamic classes grow by this [px] (kernel 2n+1), 0..50
  int vote_window_px = 3;           // side of the centred majority-vote window [px], odd, 1..15
  // Cityscapes ids that are dilated (unlabeled, ego vehicle, rectification border, out of roi,
  // dynamic, person .. bicycle, license plate); each in 0..254.
  std::vector<std::uint8_t> dilated_labels = {0,  1,  2,  3,  5,  24, 25, 26,
                                              27, 28, 29, 30, 31, 32, 33};

  static constexpr auto Fields() {
    using O = LabelOptions;
    using options::Field;
    return std::tuple{
        Field{"dilation_half_kernel_px", &O::dilation_half_kernel_px, options::Closed(0, 50)},
        Field{"vote_window_px", &O::vote_window_px, options::Closed(1, 15)},
        Field{"dilated_labels", &O::dilated_labels},
    };
  }
  void CheckRelations(options::Check& check) const;
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// labels: 8-bit label ids. Returns the label image with every class of dilated_labels grown by
// dilation_half_kernel_px (where grown areas meet, the larger id wins, as painting in ascending
// order does). Implemented as one grey-value dilation of an image that holds id + 1 on the dilated
// classes and 0 elsewhere.
cv::Mat DilateLabels(const cv::Mat& labels, const LabelOptions& options);

// Most frequent label in the window_px x window_px window centred on the pixel nearest to (u, v),
// clipped to the image; ties: the smaller id. Precondition: (u, v) inside the image.
std::uint8_t VoteLabel(const cv::Mat& labels, float u, float v, int window_px);

}  // namespace galimo
