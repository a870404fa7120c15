/* Internal: the OpenCL sources of kernels/ embedded at build time by tools/embed_kernels.py. */
#ifndef COH_RUNTIME_EMBEDDED_KERNELS_H
#define COH_RUNTIME_EMBEDDED_KERNELS_H

typedef struct coh_embedded_kernel {
  const char *file_name; /* "diffusion_operator.cl" */
  const char *source;    /* includes already inlined */
} coh_embedded_kernel;

extern const coh_embedded_kernel coh_embedded_kernels[];
extern const unsigned coh_embedded_kernel_count;

#endif
