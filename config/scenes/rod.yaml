# The paper's verification run (Chen & Bai 2015, section 3.3, figure 5): a heated stretch
# -0.5 m < x < 0.5 m of an unbounded line, 5 K/s, diffusivity 0.01 m^2/s, Gaussian kernel
# with h = spacing, spacing 0.005 m, step 1e-4 s.
scene: rod
material:
  thermal_diffusivity: 0.01       # m^2/s
initial:
  temperature: 0.0                # degC; the paper starts from 0
source:
  half_width: 0.5                 # m
  strength: 5.0                   # K/s
domain:
  # At t = 1.5 s heat has diffused sqrt(4 lambda t) = 0.24 m; 2 m leaves 1.5 m (six of
  # those lengths, erfc(6) ~ 2e-17) before the held ends, so the line is unbounded to
  # round-off.
  half_length: 2.0
particles:
  arrangement: line
  spacing: 0.005                  # m
  kernel: gaussian
  smoothing_ratio: 1.0
time:
  end: 1.5                        # s
  outputs: [0.1, 0.5, 1.0, 1.5]   # s, the paper's figure 5
  step: 1.0e-4                    # s, the paper's step (the explicit limit is ~1e-3 s)
