/* Quality figures for a synthesised solid texture that a flat (structure-less) volume cannot win,
 * and ground-truth solids with a known correct 3D answer (issue 26). Plain C11 on libc/libm; no
 * engine types, so the bench and the tests can use it on any 8-bit buffers.
 *
 * Data conventions (those of docs/solid.md):
 *   exemplar: pix[(u + w*v)*channels], row-major, channels 1 or 3;
 *   volume:   vox[(x + nx*(y + ny*z))*channels], x fastest;
 *   axis mapping (cyclic): E_x lies in the planes x = const, u along +y, v along +z; E_y in
 *   y = const, u along +z, v along +x; E_z in z = const, u along +x, v along +y. So orientation e
 *   has normal axis e, u axis (e+1)%3 and v axis (e+2)%3, and volume axis a is E_(a+2)'s u and
 *   E_(a+1)'s v (x: E_z's u and E_y's v; y: E_x's u and E_z's v; z: E_y's u and E_x's v).
 * Colour distances and W1 are in 8-bit levels; luminance is the mean of the channels.
 * Functions return 0 on success and -1 on bad arguments or failed allocation, with a message in
 * sm_last_error(); nothing here exits or aborts. Every figure is deterministic given the seed. */
#ifndef COH_BENCH_SOLID_MEASURE_H
#define COH_BENCH_SOLID_MEASURE_H

#include <stdint.h>

#define SM_MAX_LAGS 64

typedef struct {
  const uint8_t *pix;
  int w, h, channels;
} sm_image;

typedef struct {
  const uint8_t *vox;
  int nx, ny, nz, channels;
} sm_volume;

typedef struct {
  int s2e_samples;         /* random voxels per orientation for slice -> exemplar (1000) */
  int coverage_samples;    /* random exemplar pixels per exemplar for coverage (300) */
  int coverage_slice_step; /* coverage set: every step-th slice along the normal, all interior
                              in-plane positions (4) */
  int max_lag;             /* autocovariance lags 1..L, clipped to min side / 3 (12) */
  uint64_t seed;           /* sample positions (1) */
} sm_params;

typedef struct {
  double s2e[3];            /* per orientation e: mean RMS 5x5 distance of a random slice
                               neighbourhood to its nearest exemplar neighbourhood (toroidal
                               exemplar), 8-bit levels */
  double e2s[3];            /* per orientation: mean RMS distance of a random interior exemplar
                               neighbourhood to its nearest neighbourhood among the volume's
                               slices of that orientation (every coverage_slice_step-th slice,
                               positions 2 from the faces, no wrap): coverage. A flat volume
                               wins s2e where the exemplar has flat regions, never e2s */
  double slice_to_exemplar; /* mean of s2e */
  double exemplar_to_slice; /* mean of e2s */
  double two_sided;         /* (slice_to_exemplar + exemplar_to_slice) / 2 */
  double w1_channel[3];     /* per channel: W1 between the volume's and the pooled exemplars'
                               256-bin histograms (pixel counts summed over the three), 8-bit
                               levels; unused channels 0 */
  double w1;                /* mean of w1_channel over the channels */
  double acf_error[3];      /* per volume axis a (x, y, z): RMS over lags 1..L and over the two
                               exemplars whose plane contains a (E_(a+2) along u, E_(a+1) along
                               v) of (the mean, over the volume's slices of that orientation, of
                               the slice's normalised luminance autocovariance along a - the
                               exemplar's along the same direction). Each slice and exemplar is
                               normalised by its own mean and variance (a constant one: 0), so
                               slices are compared with slices and a consistent solid scores its
                               slice-to-slice variation, however anisotropic; dimensionless */
  double acf_error_mean;    /* mean of acf_error */
  double contrast;          /* std of the volume's luminance / std of the pooled exemplars'
                               luminance (all pixels of the three, one mean; a flat volume: 0) */
  double spectrum_error[3]; /* per axis a: RMS over frequencies 1..m/2 of the difference of the
                               log10 power spectra (each normalised to unit total, floor 1e-6) of
                               the volume's luminance lines along a (at most 4096 of them) and
                               the exemplar lines of that direction (E_(a+2) rows and E_(a+1)
                               columns, equally weighted), in segments of m = the shortest of
                               those lengths, at most 128; decades (a flat volume: ~4) */
  double spectrum_error_mean;
  int lags; /* L actually used */
} sm_figures;

const char *sm_last_error(void);
void sm_params_defaults(sm_params *p);

/* All figures of a volume against its three exemplars (ex[e] = E_e; the same image may be given
 * three times; sizes independent of the volume's, all sides >= 5). Exact nearest-neighbour
 * searches; the defaults take 0.1-1 s at 64^3 (structured volumes are faster than noise) and
 * 2-10 s at 128^3 on one core. */
int sm_measure(const sm_volume *vol, const sm_image ex[3], const sm_params *p, sm_figures *out);

/* Pieces of sm_measure, exposed for the tests and for reporting. */
/* For each of count 5x5 query neighbourhoods (25 x channels bytes each, rows along u, pixels
 * channel-interleaved), the RMS distance to its nearest toroidal neighbourhood of im (the
 * search behind slice_to_exemplar; exact). */
int sm_image_nearest(const sm_image *im, const uint8_t *queries, int count, double *rms);
/* W1 of two 256-bin histograms of any totals (> 0), exact integer CDF sums, one division. */
double sm_w1_hist(const uint64_t ha[256], const uint64_t hb[256]);
/* Normalised luminance autocovariance of a volume along axis (0 x, 1 y, 2 z) for lags 1..lags
 * (pairs inside the volume, no wrap; the volume's own mean and variance): acf[k-1]. A constant
 * volume gives 0 for every lag. */
int sm_volume_acf(const sm_volume *vol, int axis, int lags, double *acf);
/* The same for an image along u (dir 0) or v (dir 1). */
int sm_image_acf(const sm_image *img, int dir, int lags, double *acf);
/* Standard deviation of luminance and fraction of voxels whose luminance is > threshold. */
int sm_volume_lum_stats(const sm_volume *vol, double threshold, double *std, double *bright);
/* Slice index of orientation e (0 x, 1 y, 2 z) in exemplar layout: out is w x h x channels with
 * w = size along the u axis, h = size along the v axis. */
int sm_volume_slice(const sm_volume *vol, int e, int index, uint8_t *out, int *w, int *h);

/* The three slices p[e] = index (e = 0, 1, 2) of a cubic volume as exemplars E_x, E_y, E_z, one
 * after the other in buf (3 n^2 channels bytes); ex[e] points into buf. */
int sm_volume_exemplars(const sm_volume *vol, int index, uint8_t *buf, sm_image ex[3]);

/* ---- ground-truth solids -------------------------------------------------------------------- */

typedef enum {
  SM_TRUTH_BALLS,   /* isotropic: non-overlapping-ish balls (radii 3.05, 4, 4.9 voxels) at 200
                       on 50, bright fraction ~0.36, noise +-8 */
  SM_TRUTH_LAYERED, /* layers along z (period 8 voxels) with a gentle 3D warp (+-1.5 voxels,
                       16-voxel cells) and noise: E_x, E_y striped, E_z nearly uniform */
  SM_TRUTH_VEINED   /* marble: |sin| of a diagonal ramp (period 16 in x+y+z) plus turbulence
                       (16, 8, 4-voxel octaves): dark veins on bright, bright fraction ~0.7 */
} sm_truth_kind;

#define SM_TRUTH_DARK 50
#define SM_TRUTH_BRIGHT 200
#define SM_TRUTH_THRESHOLD 125.0 /* midway: the bright-fraction threshold on luminance */

const char *sm_truth_name(sm_truth_kind kind);
/* Fills vox (n^3 x channels bytes, channels 1 or 3; n a multiple of 16, 16..1024) with the solid;
 * periodic in all three axes, so it and its slices tile. Feature sizes are in voxels whatever n:
 * a 64^2 crop of a 128^3 solid's slice matches a 64^3 solid's slice statistically. Deterministic
 * in (kind, n, channels, seed). */
int sm_truth_generate(sm_truth_kind kind, int n, int channels, uint64_t seed, uint8_t *vox);

typedef struct {
  double bright;              /* fraction of voxels with luminance > SM_TRUTH_THRESHOLD */
  double std;                 /* luminance std, 8-bit levels */
  double acf[3][SM_MAX_LAGS]; /* per axis: 3D autocovariance (sm_volume_acf), lags 1..lags */
  double slice_acf[3][2][SM_MAX_LAGS]; /* per axis a: mean slice autocovariance along a over the
                                          slices of E_(a+2) ([0], a is u) and E_(a+1) ([1], v) */
  double slice_variation[3];  /* per axis a: sqrt of the mean over every slice that contains a
                                 (both orientations) of the squared per-slice error, the per-slice
                                 error being the RMS over lags of (that slice's autocovariance
                                 along a - its orientation's slice_acf); what one exemplar slice
                                 of a perfect solid is expected to miss by, in acf_error's units */
  double slice_bright_spread; /* std over all slices (three orientations) of their bright
                                 fraction */
  int lags;
} sm_truth_stats;

int sm_truth_statistics(const sm_volume *truth, int max_lag, sm_truth_stats *out);

typedef struct {
  double bright_ratio;   /* synth bright fraction / truth's */
  double contrast;       /* synth luminance std / truth's */
  double acf_error[3];   /* per axis: RMS over lags and both orientations of (synth slice_acf -
                            truth slice_acf), as sm_figures.acf_error */
  double acf_ratio[3];   /* acf_error / truth slice_variation (issue 26's target: <= 1.5) */
  double acf3d_error[3]; /* per axis: RMS over lags of (synth 3D acf - truth 3D acf) */
  double w1;             /* 3D vs 3D colour W1, mean over channels */
  int lags;
} sm_truth_compare;

/* A synthesised volume against the truth it should reproduce (sizes may differ; channels equal). */
int sm_compare_truth(const sm_volume *synth, const sm_volume *truth, int max_lag,
                     sm_truth_compare *out);

#endif
