# soilsph: the paper's figures and the accuracy atlas from scenario files.
# Every rule is one soilsph command; the science lives in the package.  Generated files
# go under results/ only.  See the README for the cluster profile (config/slurm).

from soilsph.workflow import sweeps
from soilsph.workflow.config import validate_config


configfile: "config/config.yaml"


CFG = validate_config(config)
SWEEPS = CFG.sweeps
# Each point's folder, name~value/name~value (Snakemake's Paramspace pattern).  sweep-point
# writes the point (its values and scenario) there as point.json, which the run and the
# gather read.
POINTS = {name: [sweeps.point_name(p) for p in sweeps.points(sweep)] for name, sweep in SWEEPS.items()}
ARRANGEMENT_FIGURE = {"rectangular": "02", "staggered": "03", "annular": "04"}
BURIED_FIGURES = ["maps", "sources"]
CYLINDER_FIGURES = ["fig07_temperature_profiles", "fig08_moisture_profiles",
                    "fig09_temperature_histories", "fig10_moisture_histories"]


def both(stem):
    return [f"results/figures/{stem}.png", f"results/figures/{stem}.pdf"]


def sweep_files(sweep, name):
    """One file of each point of ``sweep``: its point file or its result."""
    return expand("results/sweeps/{sweep}/{point}/{name}", sweep=sweep, point=POINTS[sweep], name=name)


def profile_points(wildcards):
    """The cylinder sweep's runs at the paper's resolution (R/10), one per arrangement and rule."""
    points = [p for p in sweeps.points(SWEEPS["cylinder"])
              if p.get("spacing_ratio") == 10 and p.get("operator", "brookshaw") == "brookshaw"]
    return [f"results/sweeps/cylinder/{sweeps.point_name(p)}/result.nc" for p in points]


wildcard_constraints:
    scene="[^/]+",
    sweep="[^/]+",
    arrangement="rectangular|staggered|annular",


localrules:
    sweep_point_file,  # a file of a few lines: not worth a cluster job


rule all:
    input:
        expand("results/runs/{scene}.nc", scene=CFG.scenes),
        [both(f"fig{n}_{a}") for a, n in ARRANGEMENT_FIGURE.items()],
        both("fig05_rod"),
        [both(stem) for stem in CYLINDER_FIGURES],
        expand("results/accuracy/{sweep}.{ext}", sweep=SWEEPS, ext=["nc", "csv", "md"]),
        [both(f"atlas_{s}_{kind}") for s in SWEEPS for kind in SWEEPS[s].figures],
        both("atlas_cylinder_error_profiles") if "cylinder" in SWEEPS else [],
        [both(f"buried_{kind}") for kind in BURIED_FIGURES] if CFG.buried_scene else [],
        both("drying_maps") if CFG.drying_scene else [],
        both("drying_sources") if CFG.drying_scene and CFG.drying_linear_scene else [],
        "results/stability/report.md" if CFG.stability_report else [],


rule run_scene:
    input:
        CFG.scene_file("{scene}"),
    output:
        "results/runs/{scene}.nc",
    threads: 2
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/run_{scene}.log",
    benchmark:
        "results/benchmarks/run_{scene}.tsv"
    shell:
        "soilsph run {input} -o {output} --threads {threads} 2> {log}"


rule arrangement:
    input:
        CFG.scene_file(CFG.arrangement_figures.base),
    output:
        "results/arrangements/{arrangement}.nc",
    params:
        spacing=CFG.arrangement_figures.spacing,
        radius=CFG.arrangement_figures.domain_radius,
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/arrangement_{arrangement}.log",
    shell:
        "soilsph particles {input} --set particles.arrangement={wildcards.arrangement} "
        "--set particles.spacing={params.spacing} --set domain.radius={params.radius} -o {output} 2> {log}"


rule figure_arrangement:
    input:
        "results/arrangements/{arrangement}.nc",
    output:
        png=report("results/figures/fig{number}_{arrangement}.png", caption="config/report/arrangement.rst",
                   category="Paper figures"),
        pdf="results/figures/fig{number}_{arrangement}.pdf",
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/fig{number}_{arrangement}.log",
    shell:
        "soilsph figure fig{wildcards.number} {input} -o {output.png} 2> {log}"


rule figure_rod:
    input:
        f"results/runs/{CFG.rod_scene}.nc",
    output:
        png=report("results/figures/fig05_rod.png", caption="config/report/rod.rst", category="Paper figures"),
        pdf="results/figures/fig05_rod.pdf",
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/fig05_rod.log",
    shell:
        "soilsph figure fig05 {input} -o {output.png} 2> {log}"


rule figure_cylinder:
    input:
        f"results/runs/{CFG.cylinder_scene}.nc",
    output:
        png=report("results/figures/fig{number}_{what}.png", caption="config/report/cylinder.rst",
                   category="Paper figures"),
        pdf="results/figures/fig{number}_{what}.pdf",
    wildcard_constraints:
        number="07|08|09|10",
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/fig{number}_{what}.log",
    shell:
        "soilsph figure fig{wildcards.number} {input} -o {output.png} 2> {log}"


rule figure_buried:
    input:
        f"results/runs/{CFG.buried_scene}.nc",
    output:
        png=report("results/figures/buried_{kind}.png", caption="config/report/buried.rst",
                   category="Buried sources"),
        pdf="results/figures/buried_{kind}.pdf",
    wildcard_constraints:
        kind="|".join(BURIED_FIGURES),
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/buried_{kind}.log",
    shell:
        "soilsph figure buried_{wildcards.kind} {input} -o {output.png} 2> {log}"


rule figure_drying_maps:
    input:
        f"results/runs/{CFG.drying_scene}.nc",
    output:
        png=report("results/figures/drying_maps.png", caption="config/report/drying.rst", category="Soil that dries"),
        pdf="results/figures/drying_maps.pdf",
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/drying_maps.log",
    shell:
        "soilsph figure drying_maps {input} -o {output.png} 2> {log}"


rule figure_drying_sources:
    input:
        f"results/runs/{CFG.drying_scene}.nc",
        f"results/runs/{CFG.drying_linear_scene}.nc",
    output:
        png=report("results/figures/drying_sources.png", caption="config/report/drying.rst",
                   category="Soil that dries"),
        pdf="results/figures/drying_sources.pdf",
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/drying_sources.log",
    shell:
        "soilsph figure drying_sources {input} -o {output.png} 2> {log}"


rule sweep_point_file:
    input:
        lambda w: CFG.scene_file(SWEEPS[w.sweep].base),
    output:
        "results/sweeps/{sweep}/{point}/point.json",
    params:
        fixed=lambda w: SWEEPS[w.sweep].fixed,
        atlas=CFG.atlas,
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/sweeps/{sweep}/{point}.point.log",
    shell:
        "soilsph sweep-point config/config.yaml --atlas {params.atlas} {wildcards.sweep} '{wildcards.point}' "
        "-o {output} 2> {log}"


rule sweep_point:
    input:
        "results/sweeps/{sweep}/{point}/point.json",
    output:
        "results/sweeps/{sweep}/{point}/result.nc",
    threads: 1  # one thread per job: wall times compare, and two points run at once
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/sweeps/{sweep}/{point}.log",
    benchmark:
        "results/benchmarks/sweeps/{sweep}/{point}.tsv"
    shell:
        "soilsph sweep-run {input} -o {output} --threads {threads} 2> {log}"


rule gather_sweep:
    input:
        points=lambda w: sweep_files(w.sweep, "point.json"),
        results=lambda w: sweep_files(w.sweep, "result.nc"),
    output:
        nc="results/accuracy/{sweep}.nc",
        csv="results/accuracy/{sweep}.csv",
        md="results/accuracy/{sweep}.md",
    params:
        atlas=CFG.atlas,
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/gather_{sweep}.log",
    shell:
        "soilsph sweep-gather config/config.yaml --atlas {params.atlas} {wildcards.sweep} "
        "--points {input.points} --results {input.results} --nc {output.nc} --csv {output.csv} --md {output.md} "
        "2> {log}"


rule figure_atlas:
    input:
        "results/accuracy/{sweep}.nc",
    output:
        png=report("results/figures/atlas_{sweep}_{kind}.png", caption="config/report/atlas.rst",
                   category="Accuracy atlas"),
        pdf="results/figures/atlas_{sweep}_{kind}.pdf",
    wildcard_constraints:
        kind="work_precision|convergence|response",
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/atlas_{sweep}_{kind}.log",
    shell:
        "soilsph figure {wildcards.kind} {input} -o {output.png} 2> {log}"


rule figure_error_profiles:
    input:
        profile_points,
    output:
        png=report("results/figures/atlas_cylinder_error_profiles.png", caption="config/report/atlas.rst",
                   category="Accuracy atlas"),
        pdf="results/figures/atlas_cylinder_error_profiles.pdf",
    threads: 1
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/atlas_cylinder_error_profiles.log",
    shell:
        "soilsph figure error_profiles {input} -o {output.png} 2> {log}"


rule stability_report:
    input:
        CFG.scene_file(CFG.cylinder_scene),
    output:
        report("results/stability/report.md", caption="config/report/stability.rst", category="Stability"),
    threads: 1  # many small cases: it runs beside the sweep points instead of holding both cores
    conda:
        "config/envs/soilsph.yaml"
    log:
        "results/logs/stability_report.log",
    benchmark:
        "results/benchmarks/stability_report.tsv"
    shell:
        "python -m soilsph.workflow.stability {output} --scene {input} --threads {threads} 2> {log}"
