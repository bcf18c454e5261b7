# The paper's case study (Chen & Bai 2015, section 4, figures 7-10): a cylindrical heat
# source in unsaturated soil.  Material, source and initial state are the paper's.
scene: cylinder
material:
  thermal_diffusivity: 1.0e-6           # lambda, m^2/s
  moisture_diffusivity: 1.5e-6          # D_w, m^2/s
  thermal_moisture_diffusivity: 1.0e-8  # D_T, m^2/(s K)
initial:
  temperature: 20.0                     # T0, degC
  moisture: 0.25                        # volumetric water content (printed "0.25%")
source:
  radius: 0.5                           # R, m (d = 1 m)
  strength: 2.0e-4                      # phi, K/s
domain:
  # 10 source radii.  The paper's soil is unbounded, but an unbounded plane has no
  # steady state (theta grows like log t), and the paper's late curves settle; a held
  # edge at 5 m gives that steady state, while for the first ~20 days heat has not
  # reached it (the exact solutions of the bounded and unbounded problems agree to 1e-8
  # within r <= 2 m at 5 days).  Its slowest mode decays in b^2 / (2.405^2 lambda) = 50
  # days, so 300 days is six e-foldings from steady.
  radius: 5.0
particles:
  # R/10: ten rings across the source, 31,800 particles; the source edge is a ring
  # boundary, so the source is represented exactly.
  arrangement: annular
  spacing: 0.05
  kernel: gaussian
  smoothing_ratio: 1.0
time:
  # One day to 300 days, roughly logarithmic: the paper shows early growth and the
  # approach to steady state.  The Krylov integrator is exact in time and computes
  # every output from one Lanczos basis: about 650 operator applications where explicit
  # Euler at half its stability limit (430 s) takes 60,352 steps for the same error.
  end: 2.592e7
  # days: 0.25, 0.5, 1, 2, 3, 5, 7, 10, 15, 20, 30, 45, 60, 80, 100, 125, 150, 200, 250, 300
  outputs: [21600, 43200, 86400, 172800, 259200, 432000, 604800, 864000, 1.296e+06, 1.728e+06, 2.592e+06, 3.888e+06, 5.184e+06, 6.912e+06, 8.64e+06, 1.08e+07, 1.296e+07, 1.728e+07, 2.16e+07, 2.592e+07]
  integrator: krylov
