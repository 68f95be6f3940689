#include <png.h>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/report/quicklook.hpp"

namespace lisar::report {

void writeRgbaPng(const std::filesystem::path& path, const RgbaImage& image) {
  LISAR_CHECK(image.width > 0 && image.height > 0);
  LISAR_CHECK(image.rgba.size() == std::size_t(image.width) * image.height * 4);
  AtomicOutput out(path);
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGBA;
  png.flags = PNG_IMAGE_FLAG_FAST;  // quicklooks are small: speed over the last bytes of size
  if (!png_image_write_to_file(&png, out.tempPath().c_str(), 0, image.rgba.data(), image.width * 4,
                               nullptr))
    throw Error(concat(path.string(), ": cannot write PNG: ", png.message));
  out.commit();
}

}  // namespace lisar::report
