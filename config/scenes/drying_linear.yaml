# The linear model's counterpart of drying.yaml: the same cylinder, source and sand, with
# the sand's properties held at its initial state (w = 0.25), as the paper holds its soil's.
# At this load its water content falls to 0.116 in 300 days; at the paper's load the same
# model drives it below zero (figure 8).
scene: cylinder
material:
  conductivity: 1.980208                # W/(m K): Johansen at w = 0.25
  heat_capacity: 2.185e6                # J/(m^3 K): 1.14e6 + 4.18e6 * 0.25
  moisture_diffusivity: 1.4404e-6       # m^2/s: van Genuchten - Mualem at w = 0.25
  thermal_moisture_diffusivity: 1.0e-8  # m^2/(s K)
initial:
  temperature: 20.0                     # T0, degC
  moisture: 0.25                        # volumetric water content
source:
  radius: 0.5                           # R, m
  strength: 5.0e-5                      # K/s at the initial heat capacity: q = 109 W/m^3, 86 W/m
domain:
  radius: 5.0                           # m, held at the initial state beyond
particles:
  # drying.yaml's particles, so that the two compare particle by particle.
  arrangement: rectangular
  spacing: 0.1
  kernel: gaussian
  smoothing_ratio: 1.0
  operator: corrected
time:
  end: 2.592e7
  outputs: [21600, 43200, 86400, 172800, 259200, 432000, 604800, 864000, 1.296e+06, 1.728e+06, 2.592e+06, 3.888e+06, 5.184e+06, 6.912e+06, 8.64e+06, 1.08e+07, 1.296e+07, 1.728e+07, 2.16e+07, 2.592e+07]
  integrator: krylov                    # linear ground: exact in time
