"""Column layout of the bond arrays (one row per bond; all SI).

Bonds are their own topology, separate from the contact list: each bond keeps the reference
state taken at bonding, the model parameters (so several bond models can coexist) and the
current state. ``Bonds`` (in ``store.py``) exposes the columns as named arrays.

**Hot and cold** (issue 28): the record *is* what the bond pass reads, with no second copy.
Three arrays hold a bond (the user's ``int``, ``ref``, ``par`` and ``state`` are views of
them, with the column numbers below):

- ``int`` (nb, NINT) int32 (32 B a bond): ids, the contact-list row, flags. Cold: the pass reads the
  compact per-run table ``bij`` (``bonds.table``: positions, law code, image, load slots,
  int32) instead, and touches ``int`` only at a break or a re-bond.
- ``rec`` (nb, NREC) float64, one row per bond, **hot columns first**: the inverse
  strengths Q_* (derived from P_FN..P_MC at each run entry: the brittle criterion
  multiplies), the reference state R_* at REF, then the parameters P_* at PAR, whose
  stiffnesses and dashpots P_KN..P_CR are hot and whose strengths and inelastic
  parameters P_FN..P_PULT (read by damage, plasticity and at failure, or by the user) are
  the row's cold tail. A step reads columns 0 .. NREC_HOT - 1 of a row, 136 of its 192 B.
  ``ref`` is ``rec[:, REF:REF + NREF]``, ``par`` is ``rec[:, PAR:PAR + NPAR]``.
- ``st`` (NSTATE, nb) float64, **column-wise**: one contiguous stream per state column,
  ``state`` is its transpose (nb, NSTATE). A brittle bond streams only its last dashpot
  loads S_FDN..S_FDM (24 B read and written a step: the record itself, the trapezoid's
  old loads); the recorded columns S_DN..S_KM are written at the last step of a chunk, at
  a break and by a probe; damage and plasticity read and write their own columns.

A 3D bond table fits the same scheme with more columns, not more arrays: ``rec``'s hot
head grows (the reference arms and orientations as 3-vectors or a quaternion, six
stiffnesses and dashpots: normal, a shear 2-vector, a bending 2-vector and twist) and its
cold tail holds the strengths; ``st`` grows by rows (δn, the shear vector δt, the bending
vector and the twist angle, their loads and three more dashpot loads), each still a
contiguous stream, so a brittle 3D bond's per-step traffic is again only its hot head, its
``bij`` row and its dashpot-load streams; ``int`` and ``bij`` are unchanged.
"""

# integer columns (``int``, int32)
I_ID1 = 0  # particle id of body 1
I_ID2 = 1  # particle id of body 2
I_SLOT = 2  # row of the pair in the contact list (-1: not listed)
I_INTACT = 3  # 1 intact, 0 broken
I_CRIT = 4  # failure criterion code (criteria.py)
I_INELASTIC = 5  # 0 brittle, 1 damage (linear softening), 2 damage (exponential), 3 plastic
I_REBOND = 6  # 1: a broken bond re-forms when its particles touch again
I_MODE = 7  # failure mode code once broken (criteria.MODE_*)
NINT = 8

# reference state at bonding (``ref``: ``rec`` columns REF + R_*)
R_B1X = 0  # material point I1 in the body frame of particle 1 [m]
R_B1Y = 1
R_B2X = 2  # material point I2 in the body frame of particle 2 [m]
R_B2Y = 3
R_D0 = 4  # reference centre distance [m] (R1 + R2 for a bond made at exact contact)
R_TH1 = 5  # rotation of particle 1 at bonding [rad]
R_TH2 = 6
NREF = 7

# parameters (``par``: ``rec`` columns PAR + P_*)
P_KN = 0  # normal stiffness [N/m]
P_KT = 1  # tangential stiffness [N/m]
P_KR = 2  # rotational stiffness [N m/rad]
P_CN = 3  # normal dashpot [N s/m]
P_CT = 4  # tangential dashpot [N s/m]
P_CR = 5  # rotational dashpot [N m s/rad]
P_FN = 6  # tensile strength f_n^c [N]
P_FC = 7  # compressive strength [N] (inf: never crushes)
P_FT = 8  # shear strength f_t^c [N]
P_MC = 9  # moment strength M^c [N m]
P_SOFT = 10  # damage: failure / onset load ratio s_f (> 1); exponential: its scale
P_HARD = 11  # plasticity: hardening modulus h [-]
P_PULT = 12  # plasticity: ultimate plastic measure p_u [-]
NPAR = 13

# the record ``rec``: Q_* (hot), ref (hot), par (P_KN..P_CR hot, P_FN..P_PULT cold)
Q_FN = 0  # 1 / f_n^c [1/N] (``criteria.inverse_strength``: 0 for an infinite strength)
Q_FC = 1
Q_FT = 2
Q_MC = 3  # 1 / M^c [1/(N m)]
REF = 4  # first column of the reference state
PAR = REF + NREF  # first column of the parameters
NREC_HOT = PAR + P_FN  # the columns a step reads (17)
NREC = PAR + NPAR  # 24

# state (``st`` rows, ``state`` columns; module doc)
S_DN = 0  # δn [m] (eq. 4; > 0 opening)
S_DT = 1  # δt [m] (eq. 5)
S_TH = 2  # θ [rad] (eq. 6)
# the loads, work conjugates of δn, δt, θ (conjugates.py), dashpots included: one sign
# convention everywhere (sim.bonds, sim.breaks, the criteria, VTK, CSV)
S_FN = 3  # normal load N [N], tension positive (N = k_n δn)
S_FT = 4  # tangential load T [N] (T = k_t δt)
S_M = 5  # moment M [N m] (M = k_r θ; the moment acting on particle 1 is -M)
S_KAPPA = 6  # κ (eq. 8; < 0 intact)
S_KN = 7  # normal term of κ
S_KT = 8  # shear term
S_KM = 9  # moment term
S_ETA = 10  # damage η in [0, 1]
S_SMAX = 11  # damage memory: largest load factor reached
S_DPN = 12  # plastic displacements δn^p [m], δt^p [m], θ^p [rad]
S_DPT = 13
S_DPR = 14
S_P = 15  # accumulated plastic measure p [-]
# the dashpots' loads of the last step (c_n δ̇n [N], c_t δ̇t [N], c_r θ̇ [N m]), so that the
# step's dissipation is booked with the trapezoid of the old and new loads, as velocity
# Verlet books the kinetic energy (checkpoint format 4; older ones read them as 0)
S_FDN = 16
S_FDT = 17
S_FDM = 18
NSTATE = 19

# break log rows
L_STEP = 0
L_BOND = 1
L_ID1 = 2
L_ID2 = 3
L_X = 4  # position of the bond point, the middle of I1 and I2 [m]
L_Y = 5
L_MODE = 6
L_FN = 7  # N, T, M at failure, as S_FN, S_FT, S_M
L_FT = 8
L_M = 9
L_KN = 10
L_KT = 11
L_KM = 12
NLOG = 13

# bond energy accumulators
B_DAMP = 0  # dissipated by bond dashpots
B_DAMAGE = 1  # dissipated by damage
B_PLASTIC = 2  # dissipated by plastic flow
B_BREAK = 3  # elastic energy released by brittle breaks
NBENERGY = 4
