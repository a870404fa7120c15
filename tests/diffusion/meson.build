# tests for diffusion
