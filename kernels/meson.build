# Each kernels/*.cl becomes a C string in embedded_kernels.c; #include "x.cl" lines are inlined,
# and the depfile makes an edit to an included file rebuild the embedding.
# One line a file; names start with their module (diffusion_, nystrom_, solid_, ...).
kernel_sources = files(
  'diffusion_operator.cl',
  'diffusion_mg.cl',
  'diffusion_mg_fine.cl',
  'diffusion_mg_ff.cl',
  'diffusion_mg_rap.cl',
  'diffusion_light.cl',
  'nystrom_map.cl',
  'solid_synth.cl',
  'inverse_gradient.cl',
  'polygrid_relax.cl',
)
embedded_kernels_c = custom_target('embedded_kernels',
  input: kernel_sources,
  output: 'embedded_kernels.c',
  depfile: 'embedded_kernels.c.d',
  command: [python, files('../tools/embed_kernels.py')[0], '--output', '@OUTPUT@',
            '--depfile', '@DEPFILE@', '@INPUT@'])
