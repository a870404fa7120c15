// The project's only C++: a thin extern "C" shim over OpenImageIO, built as the module
// libcoh_oiio.so (see image_oiio.h). It reads raw pixels to float with a little metadata and
// encodes raw pixels from float in a chosen sample type into memory. Every policy (sRGB transfer,
// channel conversion, format choice, status codes, files) lives in image.c. No exception escapes,
// nothing is printed: failures come back as a code plus OpenImageIO's error text.
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "image_oiio.h" /* declares the functions below extern "C" */

struct coh_oiio_input {
  std::unique_ptr<OIIO::ImageInput> in;
};

namespace {

// One line: OpenImageIO joins several messages with newlines.
void set_error(char *err, size_t err_size, const std::string &text, const char *fallback) {
  if (!err || err_size == 0) return;
  std::string line = text;
  while (!line.empty() && (line.back() == '\n' || line.back() == ' '))
    line.pop_back();
  for (size_t at = line.find('\n'); at != std::string::npos; at = line.find('\n', at))
    line.replace(at, 1, "; ");
  std::snprintf(err, err_size, "%s", line.empty() ? fallback : line.c_str());
}

// The object's own error first, then the global one; both are always drained so that
// OpenImageIO never reports "pending error" messages to stderr when the object is destroyed.
template <class T> std::string take_error(const T *obj) {
  std::string text = obj ? obj->geterror() : std::string();
  std::string global = OIIO::geterror();
  return text.empty() ? global : text;
}

int exception_code(char *err, size_t err_size) {
  try {
    throw;
  } catch (const std::bad_alloc &) {
    set_error(err, err_size, "", "out of memory in OpenImageIO");
    return COH_OIIO_NO_MEMORY;
  } catch (const std::exception &e) {
    set_error(err, err_size, std::string("OpenImageIO threw: ") + e.what(), "OpenImageIO threw");
    return COH_OIIO_INTERNAL;
  } catch (...) {
    set_error(err, err_size, "", "OpenImageIO threw an unknown exception");
    return COH_OIIO_INTERNAL;
  }
}

int coh_oiio_open(const char *path, coh_oiio_input **handle, coh_oiio_info *info, char *err,
                  size_t err_size) {
  *handle = nullptr;
  try {
    // Raw samples: without this OpenImageIO premultiplies PNG/TIFF unassociated alpha on read.
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path, &config);
    if (!in) {
      set_error(err, err_size, take_error<OIIO::ImageInput>(nullptr), "no reader accepts the file");
      return COH_OIIO_OPEN_FAILED;
    }
    const OIIO::ImageSpec &spec = in->spec();
    std::memset(info, 0, sizeof *info);
    info->width = spec.width;
    info->height = spec.height;
    info->depth = spec.depth;
    info->channels = spec.nchannels;
    info->alpha_channel = spec.alpha_channel;
    info->bits = (int)spec.format.size() * 8;
    info->is_float = spec.format.is_floating_point() ? 1 : 0;
    std::snprintf(info->color_space, sizeof info->color_space, "%s",
                  spec.get_string_attribute("oiio:ColorSpace").c_str());
    std::snprintf(info->format_name, sizeof info->format_name, "%s", in->format_name());
    info->tiff_compression = spec.get_int_attribute("tiff:Compression", 0);
    *handle = new coh_oiio_input{std::move(in)};
    return COH_OIIO_OK;
  } catch (...) {
    return exception_code(err, err_size);
  }
}

int coh_oiio_read(coh_oiio_input *handle, float *pixels, char *err, size_t err_size) {
  try {
    OIIO::ImageInput *in = handle->in.get();
    if (!in->read_image(0, 0, 0, in->spec().nchannels, OIIO::TypeDesc::FLOAT, pixels)) {
      set_error(err, err_size, take_error(in), "the pixels could not be decoded");
      return COH_OIIO_READ_FAILED;
    }
    return COH_OIIO_OK;
  } catch (...) {
    return exception_code(err, err_size);
  }
}

void coh_oiio_close(coh_oiio_input *handle) {
  if (!handle) return;
  try {
    if (handle->in) {
      handle->in->close();
      (void)take_error(handle->in.get());
    }
    delete handle;
  } catch (...) {
    // Closing a reader has nothing useful to report; the handle is gone either way.
  }
}

// Writes the file `name`, or into *memory when that is not null (the name then only selects the
// format).
int write_with(const char *name, int width, int height, int channels, int alpha_channel,
               int sample_type, const char *color_space, const float *pixels,
               std::vector<unsigned char> *memory, char *err, size_t err_size) {
  OIIO::TypeDesc type = sample_type == COH_OIIO_UINT8    ? OIIO::TypeDesc::UINT8
                        : sample_type == COH_OIIO_UINT16 ? OIIO::TypeDesc::UINT16
                        : sample_type == COH_OIIO_HALF   ? OIIO::TypeDesc::HALF
                                                         : OIIO::TypeDesc::FLOAT;
  auto out = OIIO::ImageOutput::create(name);
  if (!out || (memory && !out->supports("ioproxy"))) {
    set_error(err, err_size, take_error<OIIO::ImageOutput>(nullptr),
              "no writer for this file name");
    return COH_OIIO_NO_WRITER;
  }
  std::unique_ptr<OIIO::Filesystem::IOVecOutput> proxy;
  if (memory) {
    proxy.reset(new OIIO::Filesystem::IOVecOutput(*memory));
    if (!out->set_ioproxy(proxy.get())) {
      set_error(err, err_size, take_error(out.get()), "the writer refuses to write into memory");
      return COH_OIIO_NO_WRITER;
    }
  }
  OIIO::ImageSpec spec(width, height, channels, type);
  static const char *const names[4][4] = {{"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
  if (channels >= 1 && channels <= 4) {
    spec.channelnames.clear();
    for (int c = 0; c < channels; c++)
      spec.channelnames.emplace_back(names[channels - 1][c]);
  }
  spec.alpha_channel = alpha_channel;
  // The data are straight (not premultiplied): keep the writer from dividing by alpha.
  spec.attribute("oiio:UnassociatedAlpha", 1);
  if (color_space && *color_space) spec.attribute("oiio:ColorSpace", color_space);
  bool ok = out->open(name, spec) && out->write_image(OIIO::TypeDesc::FLOAT, pixels);
  ok = out->close() && ok;
  std::string text = take_error(out.get()); // drained on success too (see take_error)
  if (!ok || (memory && memory->empty())) {
    set_error(err, err_size, text, "the writer failed");
    return COH_OIIO_WRITE_FAILED;
  }
  return COH_OIIO_OK;
}

// Into memory (OpenImageIO's IOVecOutput proxy): the PNG writer ignores a failed fwrite and
// libjpeg's default handler exit()s on one, so these codecs are never given a file; image.c
// writes the bytes and checks every step.
int coh_oiio_encode(const char *name, int width, int height, int channels, int alpha_channel,
                    int sample_type, const char *color_space, const float *pixels,
                    unsigned char **bytes, size_t *size, char *err, size_t err_size) {
  *bytes = nullptr;
  *size = 0;
  try {
    std::vector<unsigned char> encoded;
    int rc = write_with(name, width, height, channels, alpha_channel, sample_type, color_space,
                        pixels, &encoded, err, err_size);
    if (rc != COH_OIIO_OK) return rc;
    *bytes = static_cast<unsigned char *>(std::malloc(encoded.size()));
    if (!*bytes) {
      set_error(err, err_size, "", "out of memory for the encoded image");
      return COH_OIIO_NO_MEMORY;
    }
    std::memcpy(*bytes, encoded.data(), encoded.size());
    *size = encoded.size();
    return COH_OIIO_OK;
  } catch (...) {
    return exception_code(err, err_size);
  }
}

// TIFF: OpenImageIO 2.4's TIFF writer into memory yields files without their ImageLength tag, so
// it writes by name; libtiff reports failed writes itself.
int coh_oiio_write(const char *path, int width, int height, int channels, int alpha_channel,
                   int sample_type, const char *color_space, const float *pixels, char *err,
                   size_t err_size) {
  try {
    return write_with(path, width, height, channels, alpha_channel, sample_type, color_space,
                      pixels, nullptr, err, err_size);
  } catch (...) {
    return exception_code(err, err_size);
  }
}

int coh_oiio_probe() {
  const float pixel[3] = {0.5f, 0.5f, 0.5f};
  unsigned char *bytes = nullptr;
  size_t size = 0;
  char err[256];
  int rc = coh_oiio_encode("probe.png", 1, 1, 3, -1, COH_OIIO_UINT8, nullptr, pixel, &bytes, &size,
                           err, sizeof err);
  std::free(bytes);
  return rc;
}

const coh_oiio_api module_api = {COH_OIIO_ABI,    coh_oiio_open,  coh_oiio_read, coh_oiio_close,
                                 coh_oiio_encode, coh_oiio_write, coh_oiio_probe};

} // namespace

extern "C" __attribute__((visibility("default"))) const coh_oiio_api *coh_oiio_module_api(void) {
  return &module_api;
}
