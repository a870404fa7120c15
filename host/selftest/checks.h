/* Internal: every module's self-check, one line each. A check runs its ops on `device` and on
 * `reference` (a cpu-ref context), reports each case to the sink and counts the failures. */
#ifndef COH_SELFTEST_CHECKS_H
#define COH_SELFTEST_CHECKS_H

#include "coh/selftest.h"

typedef coh_status (*coh_module_check_fn)(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                          void *user, int *failures);

coh_status coh_diffusion_operator_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                        void *user, int *failures);
coh_status coh_diffusion_multigrid_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                         void *user, int *failures);
coh_status coh_nystrom_map_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                 void *user, int *failures);
coh_status coh_solid_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink, void *user,
                           int *failures);

coh_status coh_inverse_gradient_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                      void *user, int *failures);
coh_status coh_polygrid_relax_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                    void *user, int *failures);

#endif
