preset: paper-literal
description: >
  The paper's plant and gains exactly as printed (Eq. 1 with m1 = 5200 kg, m2 = 2088.15 kg,
  R1 = 1.05 m, R2 = 5.12 m, g = 9.80; ideal actuators and sensors; no friction, no
  equilibrator). The paper's SMC-RBF (smc_rbf_paper) with sgn(s), no beta, no weight
  bounding. PAPER-NOTES predicts the printed PID diverges on this plant: whatever it does
  is reported, not hidden.
plant_base: paper
plant: {}            # the plant as it is (the truth): overrides of plant_base
# the controllers' nominal model (hil/config/model.py): derived from plant.params.PAPER,
# never from the plant overrides above nor from --mismatch (which scale the truth only)
model: {base: paper}
rate_hz: 1000
controllers:
  smc_rbf_paper:
    Lambda: [80, 80]
    gamma: [10, 10]
    nu: [10, 10]        # printed "gamma = 10" (second): read as nu, see README
    switching: sgn
    Gamma: [100, 100]
    b: 8.0
    weight_bound: none
  smc:
    Lambda: [80, 80]
    gamma: [10, 10]
    nu: [10, 10]
    switching: sgn
  pid:
    Kp: [1200, 900]
    Ki: [800, 600]
    Kd: [35, 17]
