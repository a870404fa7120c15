# tests for image (see tests/meson.build for the variables available)
