#include "synth/io/png_file.hpp"

#include <png.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace galimo::synth {
namespace {

void Append(png_structp png, png_bytep data, png_size_t size) {
  auto* out = static_cast<std::vector<unsigned char>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + size);
}

void NoFlush(png_structp) {}

// Encodes into `out`; false if libpng failed. libpng reports errors by longjmp, so nothing with a
// destructor is created between setjmp and the end of the encoding.
bool Encode(const GreyImage& image, const PngEncoding& encoding, const std::vector<png_bytep>& rows,
            std::vector<unsigned char>* out) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, out, Append, NoFlush);
  png_set_IHDR(png, info, image.width, image.height, image.bit_depth, PNG_COLOR_TYPE_GRAY,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, encoding.filter);
  png_set_compression_level(png, encoding.zlib_level);
  png_set_compression_strategy(png, encoding.zlib_strategy);
  png_write_info(png, info);
  if (image.bit_depth == 16) png_set_swap(png);  // PNG samples are big-endian
  png_write_image(png, const_cast<png_bytepp>(rows.data()));
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

Status WriteGreyPng(const std::filesystem::path& file, const GreyImage& image, const PngEncoding& encoding) {
  const size_t row_bytes = static_cast<size_t>(image.width) * (image.bit_depth / 8);
  std::vector<png_bytep> rows(image.height);
  for (int y = 0; y < image.height; ++y) {
    rows[y] = static_cast<png_bytep>(const_cast<void*>(image.data)) + y * row_bytes;
  }
  std::vector<unsigned char> bytes;
  bytes.reserve(row_bytes * image.height / 2);
  if (!Encode(image, encoding, rows, &bytes)) return Status::Error(file.string() + ": cannot encode PNG");
  std::FILE* f = std::fopen(file.c_str(), "wb");
  if (!f) return Status::Error(file.string() + ": cannot write PNG: " + std::strerror(errno));
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const int write_errno = errno;
  const bool closed = std::fclose(f) == 0;  // a full disk may show only here
  if (written && closed) return Status::Ok();
  return Status::Error(file.string() + ": cannot write PNG: " + std::strerror(written ? errno : write_errno));
}

}  // namespace galimo::synth
