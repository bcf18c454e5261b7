# soilsph workflow: scenario files in, NetCDF results and figures out (all under results/).
# The rules only name inputs and outputs; the science is in the soilsph package.

configfile: "config/config.yaml"

SCENES = config["scenes"]


rule all:
    input:
        expand("results/runs/{scene}.nc", scene=SCENES),


rule run_scene:
    input:
        "config/scenes/{scene}.yaml",
    output:
        "results/runs/{scene}.nc",
    log:
        "results/logs/run_{scene}.log",
    benchmark:
        "results/benchmarks/run_{scene}.tsv"
    shell:
        "soilsph run {input} -o {output} 2> {log}"
