#pragma once
// Grey PNG files through libpng (glue: files), with the row filter and zlib settings chosen per
// kind of image. cv::imwrite (OpenCV 4.6) cannot choose the filter, and libpng then tries all five
// on every row, which cost more than the compression itself.

#include <cstdint>
#include <filesystem>

#include "common/status.hpp"

namespace galimo::synth {

// How to encode an image; every choice is lossless (the pixels read back unchanged).
struct PngEncoding {
  int filter = 0x08;       // PNG_FILTER_* bit: one filter for every row (no per-row search)
  int zlib_level = 1;      // [0, 9]
  int zlib_strategy = 0;   // Z_DEFAULT_STRATEGY, Z_FILTERED, Z_HUFFMAN_ONLY, Z_RLE
};

// A row-major grey image: 8 or 16 bits per pixel (16-bit samples in host order).
struct GreyImage {
  int width = 0;
  int height = 0;
  int bit_depth = 8;         // 8 or 16
  const void* data = nullptr;  // width * height samples, not owned
};

// Writes `image` to `file`; errors name the file.
Status WriteGreyPng(const std::filesystem::path& file, const GreyImage& image, const PngEncoding& encoding);

}  // namespace galimo::synth
