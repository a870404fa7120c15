# tests for mesh (see tests/meson.build for the variables available)
