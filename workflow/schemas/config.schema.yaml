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
        description: Near-optimal intervals (calibration.optimise.identifiability).
        additionalProperties: false
        default: {}
        properties:
          rel_tol:
            type: number
            minimum: 0
            description: Near-optimal set, max objective <= (1 + rel_tol) * best.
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
