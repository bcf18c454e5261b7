# Soil that dries: the paper's cylinder (Chen & Bai 2015, section 4: R = 0.5 m, initially
# 20 degC and w = 0.25, a disk held at 5 m) in a quartz sand whose properties follow its
# water content.  At its initial state this sand is the paper's soil (k/C = 9.1e-7 against
# 1e-6 m^2/s, D_w = 1.44e-6 against 1.5e-6, D_T the paper's 1e-8); drying_linear.yaml is it
# with those properties held.  The source is a quarter of the paper's: at the paper's own
# load the drying sand runs far past 100 degC, which the model (no boiling) cannot describe.
scene: cylinder
material:
  # Johansen (1975), coarse: k_dry = 0.22 (dry density 2700 (1 - n)), k_sat = 2.33 W/(m K).
  conductivity: {johansen: {porosity: 0.43, quartz: 0.9, soil: coarse}}
  # C = C_dry + C_water w: (1 - n) 2.0e6 J/(m^3 K) for the quartz, 4.18e6 for the water.
  heat_capacity: {dry: 1.14e6}
  # van Genuchten - Mualem, Carsel & Parrish (1988) sand: theta_r 0.045, theta_s 0.43,
  # alpha 14.5 /m, n 2.68, K_s 8.25e-5 m/s; D_w from 2.2e-10 (nearly dry) to 1.2e-5 m^2/s.
  moisture_diffusivity: {van_genuchten: {soil: sand}}
  # The paper's D_T where the sand is wet, vanishing as the liquid does (Philip & de Vries
  # 1957: no liquid, no thermal liquid flux), so that w stays at or above 0 by the
  # equations alone.
  thermal_moisture_diffusivity: {water_content: [0.0, 0.045, 0.1, 0.43], value: [0.0, 0.0, 1.0e-8, 1.0e-8]}
initial:
  temperature: 20.0                     # T0, degC
  moisture: 0.25                        # volumetric water content
source:
  radius: 0.5                           # R, m
  strength: 5.0e-5                      # K/s at the initial heat capacity: q = 109 W/m^3, 86 W/m
domain:
  radius: 5.0                           # m, held at the initial state beyond
particles:
  # R/5 on the rectangular lattice, the cylinder's best arrangement: the source's mean
  # within 0.5 K of radial finite volumes over 300 days; R/10 takes four times as long
  # (docs/measurements.md).
  arrangement: rectangular
  spacing: 0.1
  kernel: gaussian
  smoothing_ratio: 1.0
  operator: corrected
time:
  end: 2.592e7
  # days: 0.25, 0.5, 1, 2, 3, 5, 7, 10, 15, 20, 30, 45, 60, 80, 100, 125, 150, 200, 250, 300
  outputs: [21600, 43200, 86400, 172800, 259200, 432000, 604800, 864000, 1.296e+06, 1.728e+06, 2.592e+06, 3.888e+06, 5.184e+06, 6.912e+06, 8.64e+06, 1.08e+07, 1.296e+07, 1.728e+07, 2.16e+07, 2.592e+07]
  # RKL2, its stages from each step's state (the bound moves as the sand dries).  Krylov is
  # linear only; TR-BDF2's Newton costs far more here (docs/measurements.md).
  integrator: rkl2
  step: 10800
