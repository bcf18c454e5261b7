# The pipeline's settings, validated by soilsph.workflow.config.PipelineConfig (a typo fails).
# Scene files live in config/scenes/<name>.yaml.

scenes: [rod, cylinder, buried, drying, drying_linear]  # run as they are into results/runs/<name>.nc
rod_scene: rod                   # figure 5
cylinder_scene: cylinder         # figures 7-10
buried_scene: buried             # the buried sources' maps and temperatures
drying_scene: drying             # soil that dries: water content and conductivity maps
drying_linear_scene: drying_linear  # ... and its source temperature beside the linear model's

arrangement_figures:             # figures 2-4: the cylinder scene's particles, coarse
  base: cylinder
  spacing: 0.1                   # m (R/5), so every particle is visible
  domain_radius: 1.0             # m

stability_report: true           # results/stability/report.md from soilsph.workflow.stability

# Which sweep set runs: `snakemake --cores 2 --config atlas=full` for the large one.
atlas: small

# Sweeps: one run per point of the product of the 'vary' lists (Snakemake Paramspace).
# spacing_ratio is R / spacing for the cylinder (a / spacing for the rod).
sweep_sets:
  small:
    cylinder:
      base: cylinder
      fixed:                      # 5 days, r <= 2 m: the far field does not matter at 3 m
        domain.radius: 3.0
        time.end: 432000.0
        time.outputs: [86400.0, 432000.0]
        time.integrator: krylov
      vary:
        spacing_ratio: [5, 10, 20, 40]   # four levels: three refinements for the observed order
        arrangement: [rectangular, staggered, annular]
        rule: [volume_fraction, centre]
        operator: [brookshaw, corrected]
    rod:
      base: rod
      vary:
        spacing_ratio: [25, 50, 100, 200]
        rule: [volume_fraction, centre]
        operator: [brookshaw, corrected]
    buried:
      base: buried
      fixed:                      # one day in a 1 m x 1 m trench of uniform soil: whole cells at R/5, R/10, R/20
        domain.half_width: 0.5
        domain.depth: 1.0
        material: {thermal_diffusivity: 1.0e-6, moisture_diffusivity: 1.5e-6, thermal_moisture_diffusivity: 1.0e-8}
        materials: {}
        regions: []
        time.end: 86400.0
        time.outputs: [43200.0, 86400.0]
        time.integrator: krylov
      vary:
        spacing_ratio: [5, 10, 20]
        operator: [brookshaw, corrected]
    backfill:                     # the shipped cables' steady state at full load against the backfill's conductivity
      base: buried
      fixed:
        time: {integrator: steady}
        sources.0.strength: 2.0e-3
        sources.1.strength: 2.0e-3
        sources.2.strength: 2.0e-3
      vary:
        materials.backfill.conductivity: [1.0, 1.3, 1.6, 2.0, 2.5]
      figures: [response]
      label: "backfill conductivity (W/(m K)); the native soil's is 1.0"
    load:                         # thermal runaway: the cables' steady state against their load, in soil that dries
      base: buried
      fixed:                      # IEC 60287's two-zone soil, moist inside and dry beyond a critical rise
        time: {integrator: steady}
        material: {conductivity: {two_zone: {moist: 1.0, dry: 0.4, critical_rise: 15.0, transition: 10.0}}, heat_capacity: 2.0e6}
        materials: {}
        regions: []
        initial: {temperature: 15.0}
        particles.spacing: 0.02   # m: R/2.5
        sources.0.strength: 2.0e-3  # K/s: 31.4 W/m per cable at load 1
        sources.1.strength: 2.0e-3
        sources.2.strength: 2.0e-3
      vary:
        load: [0.25, 0.5, 0.75, 1.0, 1.25, 1.5]
        material.conductivity.two_zone.dry: [1.0, 0.4]   # W/(m K): 1.0 is soil that does not dry; 0.4, IEC's nu = 2.5
      figures: [response]
      label: "load (every cable's power over 31.4 W/m)"
  full:
    cylinder:
      base: cylinder
      fixed:
        domain.radius: 3.0
        time.end: 432000.0
        time.outputs: [86400.0, 432000.0]
        time.integrator: krylov
      vary:
        spacing_ratio: [5, 10, 20, 40]
        arrangement: [rectangular, staggered, annular]
        rule: [volume_fraction, centre]
        operator: [brookshaw, corrected]
        kernel: [gaussian, wendland_c2, cubic_spline]
        smoothing: [1.0, 1.3]
    rod:
      base: rod
      vary:
        spacing_ratio: [25, 50, 100, 200, 400]
        rule: [volume_fraction, centre]
        operator: [brookshaw, corrected]
        kernel: [gaussian, wendland_c2, cubic_spline]
        smoothing: [1.0, 1.3]
