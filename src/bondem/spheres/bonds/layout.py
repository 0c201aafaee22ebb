"""Column layout of the 3D bond arrays (one row per bond; all SI): the 2D scheme of
``bondem.bonds.layout`` (issue 28) with the 3D columns.

- ``int`` (nb, NINT) int64: the 2D integer columns, unchanged (``I_ID1`` .. ``I_MODE``).
- ``rec`` (nb, NREC) float64, one row per bond: the inverse strengths Q_* (derived at each
  run entry), the reference R_* at REF, the parameters P_* at PAR. A step reads the Q_*, the
  hot reference (d0, the two lever lengths, the body-frame directions b1, b2 and the
  reference quaternion product c = q1⁰* ⊗ q2⁰) and the stiffnesses and dashpots; the
  reference orientations q1⁰, q2⁰ themselves and the strengths are read at bonding, at
  failure and by damage or plasticity.
- ``st`` (NSTATE, nb) float64, column-wise: one contiguous stream per state column. A
  brittle bond streams only its last dashpot loads (S_FD .. S_FD + 6) each step; the
  recorded columns are written at the last step of a chunk, at a break and by a probe.
"""

from __future__ import annotations

from ...bonds.layout import (  # noqa: F401 - the integer columns are those of 2D
    I_CRIT,
    I_ID1,
    I_ID2,
    I_INELASTIC,
    I_INTACT,
    I_MODE,
    I_REBOND,
    I_SLOT,
    NINT,
)

# reference state at bonding (``ref``: ``rec`` columns REF + R_*)
R_D0 = 0  # reference centre distance d0 [m]
R_L1 = 1  # lever length l1 = a1 + g/2 [m] (g = d0 - a1 - a2: I1 = I2 at bonding)
R_L2 = 2  # lever length l2 = a2 + g/2 [m]
R_B1 = 3  # b1 = Q(q1⁰)ᵀ u0: direction of I1 in the body frame of particle 1 (3) [-]
R_B2 = 6  # b2 = -Q(q2⁰)ᵀ u0 (3) [-]
R_C = 9  # c = q1⁰* ⊗ q2⁰ (4): the relative rotation is q1 ⊗ c ⊗ q2* [-]
R_Q1 = 13  # q1⁰ (w, x, y, z) [-]: the orientation of particle 1 at bonding
R_Q2 = 17  # q2⁰ [-]
NREF = 21
NREF_HOT = 13  # R_D0 .. R_C

# parameters (``par``: ``rec`` columns PAR + P_*)
P_KN = 0  # normal stiffness k_n [N/m]
P_KT = 1  # shear stiffness k_t [N/m]
P_KB = 2  # bending stiffness k_b [N m/rad]
P_KTW = 3  # twisting stiffness k_tw [N m/rad]
P_CN = 4  # dashpots c_n [N s/m], c_t [N s/m], c_b [N m s/rad], c_tw [N m s/rad]
P_CT = 5
P_CB = 6
P_CTW = 7
P_FN = 8  # tensile strength [N] (inf: never reached)
P_FC = 9  # compressive strength [N]
P_FT = 10  # shear strength [N]
P_MB = 11  # bending strength [N m]
P_MT = 12  # twisting strength [N m]
P_TANPHI = 13  # tan φ of the beam criterion (0 for the others) [-]
P_SOFT = 14  # damage: failure / onset load ratio s_f (> 1); exponential: its scale
P_HARD = 15  # plasticity: hardening modulus h [-]
P_PULT = 16  # plasticity: ultimate plastic measure p_u [-]
NPAR = 17

# the record ``rec``: Q_* (derived), ref, par
Q_FN = 0  # 1 / strength (``criteria.inverse_strength``: 0 for an infinite strength)
Q_FC = 1
Q_FT = 2
Q_MB = 3
Q_MT = 4
NQ = 5
REF = NQ
PAR = REF + NREF
NREC = PAR + NPAR

# state (``st`` rows, ``state`` columns)
S_DN = 0  # δn [m] (eq. 4; > 0 opening)
S_DT = 1  # δt (3) [m] (eq. 5 in 3D: (1 - u uᵀ)(I2 - I1))
S_PHI = 4  # relative rotation φ = log(ΔQ1 ΔQ2ᵀ) (3) [rad] (eq. 6 in 3D)
# the loads, work conjugates of (δn, δt, φ_b, φ_t), dashpots included, tension-positive
S_FN = 7  # N [N] (N = k_n δn)
S_FT = 8  # T (3) [N] (T = k_t δt)
S_MB = 11  # M_b (3) [N m] (M_b = k_b φ_b)
S_MT = 14  # M_t [N m] (M_t = k_tw φ_t)
S_KAPPA = 15  # κ (< 0 intact)
S_KN = 16  # its terms: normal, shear, bending, twist
S_KT = 17
S_KB = 18
S_KW = 19
S_ETA = 20  # damage η in [0, 1]
S_SMAX = 21  # damage memory: the largest load factor reached
S_DPN = 22  # plastic δn^p [m]
S_DPT = 23  # plastic δt^p (3) [m], components in the bond's mid frame (``geometry``)
S_DPB = 26  # plastic φ_b^p (3) [rad], components in the mid frame
S_DPW = 29  # plastic φ_t^p [rad]
S_P = 30  # accumulated plastic measure p [-]
S_FD = 31  # the dashpots' loads of the last step (7): y_n [N], y_t (3) [N], y_φ (3) [N m]
S_E0 = 38  # damage: the undamaged elastic energy of the last step, tension part [J]
S_U = 39  # the bond axis u = (x2 - x1)/d (3) [-] (recorded with the measures)
S_EEL = 42  # the elastic energy the bond stores [J] (recorded with the measures)
NSTATE = 43

# break log rows
L_STEP = 0
L_BOND = 1
L_ID1 = 2
L_ID2 = 3
L_X = 4  # the bond point, the middle of I1 and I2 (3) [m]
L_MODE = 7
L_FN = 8  # N [N], |T| [N], |M_b| [N m], M_t [N m] at failure
L_FT = 9
L_MB = 10
L_MT = 11
L_KN = 12  # the criterion's terms
L_KT = 13
L_KB = 14
L_KW = 15
NLOG = 16

# bond energy accumulators (the 2D ones)
B_DAMP = 0  # dissipated by the bond dashpots
B_DAMAGE = 1  # dissipated by damage
B_PLASTIC = 2  # dissipated by plastic flow
B_BREAK = 3  # elastic energy released by brittle breaks
NBENERGY = 4

# per-bond load rows ``bload`` (nb, NLOAD): the loads on particle 1 and the torque on 2
# (the force on 2 is minus that on 1)
F1 = 0  # (3) [N]
T1 = 3  # (3) [N m]
T2 = 6  # (3) [N m]
NLOAD = 9

PHI_LIMIT = 1.5707963267948966  # |φ| beyond π/2 breaks the bond (bending or twist: the
# rotation log is not wrapped, and its Jacobian grows without bound toward π)
