/* Coherence: an OpenCL engine for the appearance computations of translucent materials.
 * Umbrella header: version, status codes, contexts and buffers, I/O, and the compute modules. */
#ifndef COH_COH_H
#define COH_COH_H

#include "coh/version.h"
#include "coh/status.h"
#include "coh/context.h"
#include "coh/array.h"
#include "coh/npy.h"
#include "coh/exr.h"
#include "coh/image.h"
#include "coh/output_dir.h"
#include "coh/mesh.h"
#include "coh/diffusion.h"
#include "coh/nystrom.h"
#include "coh/solid.h"
#include "coh/optimize.h"
#include "coh/inverse.h"
#include "coh/polygrid.h"
#include "coh/render.h"
#include "coh/selftest.h"

#ifdef __cplusplus
extern "C" {
#endif

COH_API const char *coh_version(void); /* COH_VERSION_STRING of the library actually loaded */

#ifdef __cplusplus
}
#endif
#endif
