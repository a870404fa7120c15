/* Internal: loads the OpenImageIO module (libcoh_oiio.so, image_oiio.h) on first use.
 *
 * Where: $COH_OIIO_MODULE when set (that file only); else beside the library or program holding
 * this code (dladdr), which is where it is installed; else the build tree's host/ folder (tests
 * and programs run from the build tree, static test binaries included).
 *
 * Under a finite address-space or data limit (ulimit -v), the module is first loaded and
 * exercised in a child process: its libraries' initialisers crash (SIGSEGV at 600 MB) rather than
 * fail, which would kill the caller. A crash there is COH_ERROR_OUT_OF_MEMORY naming the limit; a
 * module that cannot be found or loaded is COH_ERROR_UNSUPPORTED. The outcome is kept: later calls
 * return the same status and message. */
#ifndef COH_IO_IMAGE_MODULE_H
#define COH_IO_IMAGE_MODULE_H

#include "coh/status.h"
#include "image_oiio.h"

coh_status coh_oiio_module(const coh_oiio_api **api);

#endif
