$schema: "https://json-schema.org/draft/2020-12/schema"
title: TabletDEM calibration workflow config
description: >
  The config of the calibration workflow (Snakefile). Validated, and missing keys filled with
  their defaults, by snakemake.utils.validate in workflow/rules/common.smk. Paths are relative
  to the project root (the folder of the Snakefile) unless absolute. Quantities of the
  workflow itself are SI numbers; the units are given in each description. Threads and
  cluster resources are not part of this config: they go in a profile (workflow/profiles/).
type: object
additionalProperties: false
properties:
  title:
    type: string
    description: Title of the calibration; the global title attribute of results/dataset.nc.
    default: "TabletDEM calibration: design, DEM runs, surrogates, Pareto front, verification"
  measured_data:
    type: string
    description: >
      Folder of the measured data set (calibration.measured.load_set): one sub-folder per
      material with metadata.yaml, tabletability.csv and compressibility.csv.
    default: data/reference
  pressure_grid:
    type: array
    description: >
      The fixed compaction-pressure grid [Pa] on which every response curve (tensile strength,
      volume reduction) is compared, fitted and optimised; increasing, inside both the DEM
      runs' tablet pressures and the measured range (values outside are NaN and make a run
      unusable).
    items: {type: number, exclusiveMinimum: 0}
    minItems: 2
    default: [30000, 45000, 60000, 75000, 90000, 105000, 120000]
  seeds:
    type: object
    description: >
      Every seed of the calibration; a material's seed of a stage is this value plus 1000 times
      the material's position in 'materials'. Same config and seeds give the same dataset.
    additionalProperties: false
    default: {}
    properties:
      design:
        type: integer
        description: Optimal Latin hypercube of the training points (held-out points use it + 1).
        default: 1
      dem:
        type: integer
        description: >
          Seed of every DEM run (the packing); one seed for all design points (common random
          numbers: the runs differ only by their parameters).
        default: 11
      surrogate:
        type: integer
        description: Kriging hyper-parameter restarts and the sensitivity sample.
        default: 2
      optimiser:
        type: integer
        description: NSGA-II and the identifiability walks.
        default: 3
  design:
    type: object
    description: Design of the DEM runs (the same for every material).
    additionalProperties: false
    default: {}
    properties:
      n_train:
        type: integer
        minimum: 3
        description: Training points per material (fitted by the surrogates).
        default: 12
      n_test:
        type: integer
        minimum: 0
        description: >
          Held-out points per material, a separate optimal Latin hypercube, never fitted: they
          validate the surrogates (at least 2 for held-out metrics).
        default: 4
      criterion:
        type: string
        enum: [maximin, cd2]
        description: Optimality criterion of the Latin hypercube (maximin distance or centred L2 discrepancy).
        default: maximin
  dem:
    type: object
    description: DEM runs (tabletdem press).
    additionalProperties: false
    default: {}
    properties:
      keep_failed_runs:
        type: boolean
        description: >
          A run that stopped (unstable, exit 1; a stage that could not reach its goal, exit 3)
          is kept as that point's result, marked not usable and left out of the fits (true),
          or fails the job (false). A config error always fails the job.
        default: true
  surrogate:
    type: object
    description: Kriging surrogates (calibration.surrogate.CurveSurrogate), one per response curve.
    additionalProperties: false
    default: {}
    properties:
      noise:
        type: boolean
        description: Fit a white-noise term (the DEM run-to-run scatter).
        default: true
      r2_min:
        type: number
        minimum: 0
        maximum: 1
        description: A surrogate with leave-one-out or held-out R2 below this is flagged poor in the report.
        default: 0.8
      n_sensitivity:
        type: integer
        minimum: 16
        description: Base samples of the variance-based sensitivity estimate on the surrogate.
        default: 512
  optimiser:
    type: object
    description: NSGA-II on the surrogates (calibration.optimise.nsga2) and the compromise.
    additionalProperties: false
    default: {}
    properties:
      pop_size:
        type: integer
        minimum: 4
        description: Population size.
        default: 40
      generations:
        type: integer
        minimum: 1
        description: Number of generations.
        default: 60
      use_measured_std:
        type: boolean
        description: >
          Scale each misfit by the measured standard deviation per grid point where known
          (chi-like), else by the range of the measured curve.
        default: true
      compromise:
        type: string
        enum: [knee]
        description: Rule that picks the calibrated point on the Pareto front (the knee point).
        default: knee
      identifiability:
        type: object
        description: Parameter intervals and which parameters the data identify (calibration.pipeline.optimise_stage, calibration.optimise.identifiability).
        additionalProperties: false
        default: {}
        properties:
          rule:
            type: string
            enum: [implausibility, misfit]
            description: >
              implausibility - the non-implausible set of history matching, every point whose largest
              |measured - predicted| / sqrt(measured var + surrogate var) is at most cutoff (the
              surrogate's uncertainty widens the intervals); misfit - max objective <= (1 + rel_tol) * best
              (ignores that uncertainty).
            default: implausibility
          cutoff:
            type: number
            exclusiveMinimum: 0
            description: Implausibility cut (3, the three-sigma rule; raised to (1 + rel_tol) x the best point's where no point reaches it).
            default: 3.0
          rel_tol:
            type: number
            minimum: 0
            description: Near-optimal set (rule misfit), max objective <= (1 + rel_tol) * best; with rule implausibility, the cut where no point reaches cutoff.
            default: 0.1
          width_fraction:
            type: number
            exclusiveMinimum: 0
            maximum: 1
            description: A parameter is identified when its interval is narrower than this fraction of its bounds.
            default: 0.3
          n_chains:
            type: integer
            minimum: 1
            description: Random walks exploring the near-optimal set.
            default: 50
          n_steps:
            type: integer
            minimum: 1
            description: Steps per walk.
            default: 100
  report:
    type: object
    description: Report figures.
    additionalProperties: false
    default: {}
    properties:
      dpi:
        type: integer
        minimum: 50
        description: Resolution of the PNG figures.
        default: 110
  studies:
    type: object
    description: >
      The source study's three studies run at the calibrated parameters and its six findings
      decided from the runs (calibration/studies, workflow/rules/studies.smk, issue #7): a PGS +
      MCC mixture, special-shaped primaries, special-shaped clusters. Each case is one press run
      per seed (fill, compaction to press.compaction.target_pressure, unloading, diametrical
      compression); small scales cannot resolve small differences.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        description: Run the studies as part of the default target (rule all) and collect them into the dataset.
        default: true
      seeds:
        type: array
        description: Replicate seeds; every case runs once per seed (the intervals and tests are over them).
        items: {type: integer, minimum: 0}
        minItems: 1
        default: [1, 2]
      template:
        type: object
        description: >
          Run-config templates per study; null takes the calibrated material's template
          (materials.<m>.template) or data/reference/templates/<m>.yaml (the mixture: blend).
        additionalProperties: false
        default: {}
        properties:
          mixture: {type: [string, "null"], description: Template of the mixture (two species and their pair)., default: data/reference/templates/blend.yaml}
          particles: {type: [string, "null"], description: Template of the special-particles study., default: null}
          clusters: {type: [string, "null"], description: Template of the special-clusters study., default: null}
      eject:
        type: boolean
        description: >
          Eject the tablet and let it rest before the hardness test (with the default press
          overrides through a one-thickness bore, press.ejection.slide 1, and a 0.2 ms rest).
          false: from the die straight onto the plates; the tablet then springs out radially
          (0.2-1.7 % of its diameter in the calibration runs) into plates set 0.05 primary radii
          away, and the first force samples are its spring-back, not the test's load.
        default: true
      frame_every:
        type: integer
        minimum: 1
        description: Force samples of the hardness test between frames of the strong network (arches, lost contacts).
        default: 1
      sections:
        type: integer
        minimum: 0
        description: >
          Mid-plane sections (x = 0: cut particles, intact bonds, contacts and their forces)
          kept per run, evenly spaced over the compaction records with the first and the last
          (the peak); the enlarged views at the characteristic points take the nearest. 0: none.
        default: 24
      crack_travel:
        type: number
        minimum: 0
        description: >
          Plate travel after the break is detected, as a fraction of the tablet diameter, over
          which the hardness test goes on so the crack opens (lost contacts and bonds, F4).
        default: 0.04
      scale:
        type: object
        description: Geometry of every study run (SI).
        additionalProperties: false
        default: {}
        properties:
          die_diameter: {type: number, exclusiveMinimum: 0, description: "Die diameter [m].", default: 6.0e-4}
          die_height: {type: number, exclusiveMinimum: 0, description: "Die height [m].", default: 9.0e-4}
          fill_height: {type: number, exclusiveMinimum: 0, description: "Height of the random granule placement [m].", default: 8.0e-4}
          outer_size: {type: number, exclusiveMinimum: 0, description: "Granule radius [m]; other outer shapes have the same volume.", default: 1.2e-4}
          primary_radius: {type: number, exclusiveMinimum: 0, description: "Primary radius [m]; multisphere primaries have the volume of this sphere.", default: 2.5e-5}
          target_solid_fraction: {type: number, exclusiveMinimum: 0, maximum: 0.74, description: "Solid fraction of the sphere-primary granules [1]; one every outer shape reaches (a rhombohedron of 0.12 mm reaches 0.447 with 25 um primaries).", default: 0.4}
      press:
        type: object
        description: >
          Overrides of every study run (calibration.dem_config paths, SI values): one tablet, a
          quicker settling criterion, a finer record interval (the stage detection of F1), the
          calibration's plate speed, an ejection through one tablet thickness of bore and the
          calibration's 0.2 ms rest (see eject), and the engine's overlap guard at 0.7 (the blend
          template's): at a calibrated point of soft, sticky particles a primary of a cylinder
          granule reached 50 % of its radius, which stops the run, not a numerical blow-up.
        default: {"press.compaction.branch_pressures": [], "press.fill.energy_ratio": 0.01, "press.record_interval": 5.0e-5, "press.hardness.plate_speed": 0.05, "press.ejection.slide": 1.0, "press.rest.time": 2.0e-4, "numerics.max_overlap_fraction": 0.7}
      mixture:
        type: object
        description: Study 1, PGS and MCC granules mixed in one die.
        additionalProperties: false
        default: {}
        properties:
          granules: {type: integer, minimum: 2, description: Granules in the die., default: 6}
          pgs_fraction: {type: number, minimum: 0, maximum: 1, description: Number fraction of PGS granules., default: 0.5}
          overrides: {type: object, description: Further overrides of this study's configs., default: {}}
      particles:
        type: object
        description: Study 2, granules of multisphere primaries (quad, triple, dual, spheroid).
        additionalProperties: false
        default: {}
        properties:
          material: {type: string, description: Material (species of its template)., default: pgs}
          granules: {type: integer, minimum: 1, description: Granules in the die., default: 3}
          order: {type: array, items: {type: string, enum: [quad, triple, dual, spheroid]}, description: The study's hardness order (F5) and the cases run., default: [quad, triple, dual, spheroid]}
          overlap_ratio: {type: number, minimum: 0, maximum: 0.9, description: Overlap / diameter of the members of quad / triple / dual., default: 0.3}
          spheroid_aspect: {type: number, minimum: 1, description: Aspect ratio of the 5-sphere prolate spheroid., default: 2.0}
          target_solid_fraction: {type: number, exclusiveMinimum: 0, maximum: 0.74, description: Union-volume solid fraction of the granules., default: 0.4}
          overrides: {type: object, description: "Further overrides of this study's configs. Members of multisphere bodies sink deeper under the calibrated EEPA adhesion and plasticity (a dual member reached 70 % of its radius at 4e-7 and 2e-7 s alike, so not a time-step effect): the engine's overlap guard is raised to 0.95 here.", default: {"numerics.max_overlap_fraction": 0.95}}
      clusters:
        type: object
        description: Study 3, granules of sphere primaries with these outer shapes (equal volume).
        additionalProperties: false
        default: {}
        properties:
          material: {type: string, description: Material (species of its template)., default: pgs}
          granules: {type: integer, minimum: 1, description: Granules in the die., default: 4}
          shapes: {type: array, items: {type: string, enum: [sphere, cylinder, cube, rhombohedron]}, description: Outer shapes run (F6)., default: [sphere, cylinder, cube, rhombohedron]}
          die_diameter:
            type: [number, "null"]
            exclusiveMinimum: 0
            description: >
              Die diameter of this study [m] (null: studies.scale.die_diameter). The cube and
              rhombohedron granules of the sphere granule's volume reach 0.17-0.2 mm from their
              centres and do not fit four to a 0.6 mm die.
            default: 8.0e-4
          rhombohedron_angle:
            type: number
            exclusiveMinimum: 0
            exclusiveMaximum: 120
            description: >
              Edge angle of the rhombohedron [deg]. 80 by default: the 60-degree rhombohedron of
              the granule volume reaches 0.27 mm from its centre (its long diagonal), and no four
              of them fit without overlap of their bounding spheres in the 0.6 mm die.
            default: 80.0
          placement:
            type: string
            enum: [bounding_sphere, primaries]
            description: >
              How the die fill places the granules: bounding spheres apart (the default), or
              no primary overlapping another granule's (dem/config_clusters.py, random
              overlap_check). Ten cube, cylinder or 60-degree rhombohedron granules of the
              0.15 mm sphere's volume do not fit a 0.8 mm die by their bounding spheres.
            default: bounding_sphere
          overrides: {type: object, description: Further overrides of this study's configs., default: {}}
      findings:
        type: object
        description: Settings of the finding statistics (calibration/studies/findings.py), fixed before the runs.
        additionalProperties: false
        default: {}
        properties:
          alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: Significance level of F5 and F6., default: 0.05}
          equivalence_margin: {type: number, exclusiveMinimum: 0, description: "F6 TOST margin, fraction of the pooled mean hardness.", default: 0.2}
          broken_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, description: F2 fraction of a species' bonds broken., default: 0.1}
          stage_smoothing_window: {type: integer, minimum: 1, description: F1 running-mean window of the stage detection (odd)., default: 11}
          stage_reference:
            type: object
            description: "F1, the study's schedule [s]: loading start, end of rearrangement, end of breakage, end of loading."
            additionalProperties: false
            default: {}
            properties:
              start: {type: number, description: "[s]", default: 0.02}
              rearrangement_end: {type: number, description: "[s]", default: 0.03}
              breakage_end: {type: number, description: "[s]", default: 0.06}
              loading_end: {type: number, description: "[s]", default: 0.075}
          stage_tolerance: {type: number, minimum: 0, description: F1 largest difference of a boundary (fraction of loading) that agrees., default: 0.15}
          arch_symmetry_min: {type: number, minimum: 0, maximum: 1, description: F4 arch symmetry that counts as symmetric., default: 0.8}
          first_break_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, description: F4 fraction of the test's breaks that are the first., default: 0.1}
          crack_band: {type: number, exclusiveMinimum: 0, maximum: 1, description: "F4 half width of the loading-diameter band / R.", default: 0.2}
  discrepancy:
    type: object
    description: >
      The discrepancy workflow (workflow/rules/discrepancy.smk, README.md "Discrepancy
      workflow"): for each case, a measured data set in the data/ format with punch_curves.csv,
      find where the base model (every candidate effect off) misses the data, name the missing
      effect, add it and confirm the closed gap with real DEM runs.
    additionalProperties: false
    default: {}
    properties:
      enabled:
        type: boolean
        description: Run the discrepancy cases as part of the default target.
        default: false
      setup:
        type: string
        description: >
          The set-up YAML (base model template, calibration-scale overrides, calibrated
          parameters theta, design size, seeds, analysis settings), as for tabletdem
          discrepancy --setup.
        default: config/discrepancy/pgs.yaml
      cases:
        type: object
        description: "Case name: {measured: data set folder}; every case is analysed on its own."
        default: {}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [measured]
          properties:
            measured:
              type: string
              description: Folder of the measured (or tabletdem synthesize) data set.
              default: data/synthetic/pgs_wall_friction_tiny
  materials:
    type: object
    description: >
      The materials to calibrate, each by its name (the sub-folder of measured_data). Each is
      calibrated on its own: design, runs, surrogates, optimisation and verification.
    minProperties: 1
    default:
      pgs:
        parameters:
          - {name: shear_modulus, low: 6.0e+6, high: 2.5e+7, units: Pa, scale: log,
             target: species.pgs.shear_modulus, description: particle shear modulus}
          - {name: pull_off_force, low: -1.2e-4, high: -3.0e-5, units: N, scale: linear,
             target: species.pgs.interaction.pull_off_force, description: EEPA pull-off force}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [parameters]
      properties:
        template:
          type: [string, "null"]
          description: >
            Press run config (tabletdem press) of the material; null means
            data/reference/templates/<material>.yaml.
          default: null
        measured:
          type: [string, "null"]
          description: Name of the material in measured_data; null means the material's own name.
          default: null
        overrides:
          type: object
          description: >
            The calibration scale, applied to the template before the parameters: a mapping
            {target path: value}, a number (SI) set by calibration.dem_config.point_config
            (e.g. particles.random.count: 8, press.tooling.diameter: 7.0e-4) or any other
            value set verbatim at a plain mapping path (e.g. press.compaction.branch_pressures:
            [0.05 MPa, 0.1 MPa]). Empty: the template as it is.
          default: {}
        parameters:
          type: array
          description: The calibrated DEM parameters (calibration.parameters.Parameter); at least one.
          minItems: 1
          default: []
          items:
            type: object
            additionalProperties: false
            required: [name, low, high, units, target]
            properties:
              name:
                type: string
                pattern: "^[a-z][a-z0-9_]*$"
                description: Identifier (lower case, digits, underscores); the dataset's parameter label.
                default: parameter
              low:
                type: number
                description: Lower bound, in the parameter's units (> 0 for scale log).
                default: 0
              high:
                type: number
                description: Upper bound, in the parameter's units (> low).
                default: 1
              units:
                type: string
                description: UDUNITS string of the value (Pa, N, 1, ...); values are SI.
                default: "1"
              scale:
                type: string
                enum: [linear, log]
                description: Map of the unit interval to [low, high] (log for quantities spanning decades).
                default: linear
              target:
                type: string
                description: >
                  Field of the DEM run config the value sets (calibration.dem_config, e.g.
                  species.pgs.shear_modulus, particles.bonds.critical_normal_stress,
                  interactions[pgs,mcc].pull_off_force).
                default: ""
              description:
                type: string
                description: Free text for the report.
                default: ""
required: [materials]
