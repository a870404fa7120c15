# Programs that embed the library as a user would: only <coh/coh.h> and OpenCL.
example_embed = executable('embed_caller_context', 'embed_caller_context.c',
                           dependencies: [libcoh_dep, m_dep])
