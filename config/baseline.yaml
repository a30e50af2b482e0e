# nlg-sim baseline parameters: Table 1 of the paper (Sura & Suryanarayan, "Lateral Response of
# Nose-Wheel Landing Gear System to Ground-Induced Excitation") plus documented assumptions for
# what the paper leaves out. SI units throughout (angles in rad). Every key is required; unknown
# keys are refused. Why each assumed value was chosen: docs/parameters.md.
#
# source: T1 = Table 1 as printed, T1* = Table 1 converted to SI, A = assumption (docs/parameters.md)

gear:
  # --- inertia -------------------------------------------------------------------------------
  m: 22.0             # kg        T1   mass of the wheel-strut assembly
  I_cg: 0.198         # kg m^2    T1   yaw inertia of the wheel-strut assembly about its c.g.
  I_P: 0.12           # kg m^2    A    polar inertia of both wheels+tyres about the axle
  I_alpha: 0.24       # kg m^2    A    roll inertia of the wheel assembly about the fore-aft axis at the hub
  # --- geometry ------------------------------------------------------------------------------
  L: 0.075            # m         T1   trail: axle to gear vertical axis
  L_cg: 0.0675        # m         T1   c.g. of the wheel-strut assembly to gear vertical axis
  R: 0.175            # m         T1   rolling radius
  L_aw: 0.15          # m         A    wheel plane to gear vertical axis (half the dual-wheel track)
  gamma: 0.0          # rad       T1   gear attitude angle, positive wheel forward (0 deg)
  theta_fp: 0.0005    # rad       T1   torsional free play (half gap, Eq. 24)
  # --- loads ---------------------------------------------------------------------------------
  N: 10000.0          # N         T1   gear vertical reaction (static)
  # --- stiffness -----------------------------------------------------------------------------
  K_S: 542830.0       # N/m       T1*  lateral stiffness of the strut (542.83 kN/m)
  Omega: 3.0          # -         T1   omega_theta / omega_S, sets K_theta = I (Omega omega_S)^2
  K_alpha: 400000.0   # N m/rad   T1*  roll stiffness (printed as 400 kN/m; used as N m/rad)
  # --- damping (fractions of critical of the uncoupled modes; docs/parameters.md) -------------
  zeta_S: 0.01        # -         T1   C_S = 1 %  -> C_S = 2 zeta_S sqrt(K_S m)
  zeta_theta: 0.02    # -         T1   C_theta = 2 % -> C_theta = 2 zeta_theta sqrt(K_theta I)
  zeta_alpha: 0.02    # -         A    C_alpha = 2 zeta_alpha sqrt(K_alpha I_alpha)
  C_Sh: 0.0           # N m s/rad T1   shimmy damper (equivalent viscous, torsion)
  # --- tyre (Moreland point contact, Eqs 7-9) -------------------------------------------------
  K_Delta: 238750.0   # N/m       T1*  tyre lateral stiffness
  C_Delta: 205.0      # N s/m     T1   tyre lateral damping
  K_psi: 665.0        # N m/rad   T1   tyre torsional stiffness
  C_psi: 0.7          # N m s/rad T1   tyre torsional damping
  C1: 0.0010886       # s         T1   tyre yaw time constant
  C: 2.356e-5         # rad/N     T1   tyre yaw coefficient
  K_Zt: 250000.0      # N/m       T1*  tyre vertical stiffness (each tyre)
  mu_r: 0.02          # -         T1   rolling friction coefficient

runway:
  S_y: 0.30           # m         A    lateral distance between the two tyre contact points (2 L_aw)
  omega_o: 2.0        # cycle/m   A    spatial cut-off of the PSD, Eq. 1
  N_ng: 10000.0       # N         A    nose load in Eq. 4 (taken equal to N)
  eta_rc: 1.0e-6      # m         T1   roughness constant (0.01e-4)
  nu: 0.5             # cycle/m   T1   correlation constant

# The vertical path from the runway to the gear's load N' = N - F_zex (Eq. 25); core/vertical_path.py,
# docs/runway.md "Vertical path". Default rigid-eq4: the paper's Eq. 4 (F_zex = N_ng/g Zdd), kept as the
# default so that every reproduction of the paper's figures runs the paper's model bit for bit; it lets
# N' go negative (flagged wheel_unloaded: at w_o = 2 cycle/m often, even on the smooth runway at speed).
# tyre-spring: the physical path (the wheel's unsprung mass on the tyres' K_Zt with the oleo above it,
# lift-off, N' >= 0 always); the demo runs it. The four numbers below are used by tyre-spring only.
vertical:
  vertical_model: rigid-eq4   # -       choice  rigid-eq4 | tyre-spring
  unsprung_mass: 22.0         # kg      A   axle + wheels + tyres + oleo piston: Table 1's m (the wheel-strut
                              #             assembly) as the only mass figure the paper gives; the part below
                              #             the oleo is somewhat lighter (a higher wheel-hop frequency)
  strut_stiffness: 130000.0   # N/m     A   oleo gas spring at the static stroke, k = n N / h_gas with polytropic
                              #             index n = 1.3 and an equivalent gas column h_gas = 0.1 m at static
                              #             (k = 1.3 x 10 kN / 0.1 m); nose heave on oleo + tyres ~1.6 Hz
  strut_damping: 4000.0       # N s/m   A   linearised oleo orifice damping: ~20 % of critical of that nose
                              #             heave uncoupled (12.5 % in the coupled path's heave mode; orifices are sized for landing; the equivalent viscous
                              #             value at taxi amplitudes is lower and amplitude dependent)
  tyre_damping: 150.0         # N s/m   A   each tyre: ~5 % of critical of the wheel on both tyres
                              #             (2 x 150 / (2 sqrt(2 K_Zt m_u))); tyre hysteresis is small; the
                              #             coupled wheel hop is 59 % damped, by the oleo
