# Real literature anchor points for a plausibility check of calibrated models (REAL values, not
# synthetic).  As given in the project's reference notes (shared/README.md, "Real reference
# figures for plausibility checks"), which cite no primary source for them; no public measured
# pressure-strength or pressure-density CURVES for these materials were found.
# Reader: calibration.measured.load_literature (quantities to SI).  Note: the bundled reference
# set runs at G / 100, so its pressures are ~100x below real ones; compare dimensionless
# figures (solid fractions) or rescale pressures by the modulus factor.
source: "shared/README.md (TabletDEM reference notes), 'Real reference figures for plausibility checks'; no primary citation given there"
anchors:
  - material: mcc
    grade: microcrystalline cellulose
    quantity: tensile_strength
    value: 8.69 MPa
    at: {solid_fraction: 0.85}
    note: tablet tensile strength at solid fraction 0.85
  - material: mcc
    grade: microcrystalline cellulose
    quantity: heckel_yield_pressure
    value: 80 MPa
    approximate: true
    note: Heckel mean yield pressure, "about 80 MPa"
  - material: mcc
    grade: microcrystalline cellulose
    quantity: true_density
    range: [1.42 g/cm3, 1.46 g/cm3]
  - material: mcc
    grade: Avicel PH-102
    quantity: particle_size
    value: 100 um
    approximate: true
  - material: mcc
    grade: Avicel PH-102
    quantity: bulk_density
    range: [0.28 g/mL, 0.33 g/mL]
    note: loose bulk density
  - material: pgs
    grade: Starch 1500 (pregelatinised starch)
    quantity: bulk_density
    value: 0.62 g/mL
  - material: pgs
    grade: Starch 1500 (pregelatinised starch)
    quantity: tapped_density
    value: 0.73 g/mL
