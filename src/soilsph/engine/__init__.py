"""The numerical core: particles, kernels, the SPH operator, its hot loops, the linear
system and the integrators.  Plain arrays in and out; it knows no scene, no exact
solution and no file."""
