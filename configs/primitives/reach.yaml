# Reaching (paper Fig. 6): both feet fixed, the horizontal CoG fixed at the centre of the support
# polygon, the left hand and the right hand's orientation held; eta2 = (z_g, phi_b, q_b, p_rh)
# through via points, minimizing the operational-space acceleration (eq. 8), the paper's choice.
format: 1
name: reach
kind: reaching
parameters:
  target_offset: [0.40, -0.10, 0.35]   # right-hand target relative to half-sitting [m]: far forward and up
  duration: 2.0                        # [s]
  via_points: 5                        # including both ends
  samples: 25                          # quadrature samples
  maxiter: 100                         # SLSQP iterations
  ftol: 1.0e-4                         # SLSQP's objective tolerance: 43 iterations instead of 80 at 1e-6, the objective 0.2 % higher
objective:
  objective: os_accel                  # torque | torque_gc | os_accel | joint_accel (eqs. 7-9)
