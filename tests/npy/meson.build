# tests for npy (see tests/meson.build for the variables available)
