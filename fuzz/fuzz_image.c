/* libFuzzer target: images through the engine's sniffing and checks, then OpenImageIO (PNG, JPEG,
 * TIFF; EXR through OpenEXR), with each of the channel conversions a caller may ask for. */
#include "coh/coh.h"
#include "fuzz_input.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  static const unsigned flags[] = {0, COH_IMAGE_AS_GREY, COH_IMAGE_AS_RGB, COH_IMAGE_KEEP_ENCODING};
  if (size < 1) return 0;
  /* the first byte picks the conversion; the rest is the file */
  const char *path = fuzz_file("input.img", data + 1, size - 1);
  coh_image img;
  memset(&img, 0, sizeof img);
  if (coh_image_read(path, &img, flags[data[0] % 4]) == COH_SUCCESS) coh_image_free(&img);
  return 0;
}
