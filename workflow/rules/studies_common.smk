# Study cases, seeds and the get_* helpers of the study rules (workflow/rules/studies.smk).
STUDY_CASES = {
    "mixture": ["mixture"],
    "particles": list(config["studies"]["particles"]["order"]),
    "clusters": list(config["studies"]["clusters"]["shapes"]),
}
STUDY_SEEDS = list(config["studies"]["seeds"])
STUDY_FIGURES = ["micromechanics", "hardness", "crack_paths", "enlarged_view", "particles_micromechanics"]


wildcard_constraints:
    study="mixture|particles|clusters",
    case=r"[a-z]+",
    seed=r"\d+",


def get_study_runs():
    return [
        f"results/studies/{study}/{case}/seed{seed}.nc"
        for study, cases in STUDY_CASES.items()
        for case in cases
        for seed in STUDY_SEEDS
    ]


def get_study_findings():
    """The findings dataset when the studies are enabled (an input of collect_dataset)."""
    return ["results/studies/findings.nc"] if config["studies"]["enabled"] else []


def get_study_outputs():
    if not config["studies"]["enabled"]:
        return []
    return ["results/report/studies/findings.md"] + expand(
        "results/report/studies/{figure}.png", figure=STUDY_FIGURES
    )


def get_study_template(wildcards):
    given = config["studies"]["template"][wildcards.study]
    if given:
        return project_path(given)
    material = config["studies"][wildcards.study]["material"]
    if material in config["materials"] and config["materials"][material]["template"]:
        return project_path(config["materials"][material]["template"])
    return project_path(f"data/reference/templates/{material}.yaml")
