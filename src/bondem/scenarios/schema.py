"""The typed schema of scenario files (TOML), with defaults and units.

A scenario file has the sections ``[sample]``, ``[contact]``, ``[bond]``, ``[loading]`` and
``[output]`` plus top-level keys ``test``, ``seed`` and ``threads``. Every section and key is
optional: the defaults are the flagship demo (a glued sample of about 3000 disks with
paraboloid bonds in uniaxial compression,
writing VTK frames). An unknown key, a wrong type or a value out of
range is an error naming the key, the value and what is allowed, raised before any
computation starts. Validation is pydantic's (``extra="forbid"``); ``load`` turns its
errors into one ``BondemInputError``.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..validation import BondemInputError

MAX_DISKS = 10_000_000  # a sample estimated to hold more disks is refused (memory, time)
PACKING_FRACTION = 0.82  # as generation.dense_rectangle, for that estimate


class _Section(BaseModel):
    # strict: a number must be a number (no "0.1" strings, no booleans), an integer an
    # integer; no NaN or Inf unless a field says so
    model_config = ConfigDict(extra="forbid", validate_default=True, strict=True,
                              allow_inf_nan=False)


class ContactLaw(_Section):
    """A contact law's keys: ``[contact]`` (which adds friction and match_hertz) and
    ``[sample.compaction_contact]`` (the compaction's own law; its friction is
    ``sample.compaction_friction``)."""

    law: Literal["linear", "hertz", "luding"] = "linear"
    kn: float = Field(1e8, gt=0, description="linear normal stiffness; Luding: the plastic "
                      "loading slope k1 [N/m] (not used with match_hertz: computed)")
    kt: float | None = Field(None, ge=0, description="tangential stiffness [N/m] (kn/2; "
                             "match_hertz: Mindlin's 8 G* sqrt(R* δ̄))")
    young: float | None = Field(None, gt=0, description="Hertz, match_hertz: particle "
                                "modulus E [Pa]")
    poisson: float | None = Field(None, gt=-1, lt=0.5, description="Hertz, match_hertz: "
                                  "ν [-]")
    unloading_kn: float | None = Field(None, gt=0, description="Luding: elastic un/reloading "
                                       "slope k2 >= kn [N/m] (eq. 10)")
    adhesion_kn: float = Field(0.0, ge=0, description="Luding: adhesive slope kc [N/m]")
    plastic_limit: float | None = Field(None, gt=0, description="Luding: flow limit φ_f of "
                                        "the k2(δmax) option [-] (none: k2 constant)")
    damping_ratio: float | None = Field(None, ge=0, lt=1, description="ζ [-]; linear, "
                                        "Luding: 0.1 when neither it nor restitution is "
                                        "given; Hertz: on the tangent stiffness (Tsuji), "
                                        "none when neither is given")
    restitution: float | None = Field(None, ge=0, le=1, description="target e [-]")
    rolling_stiffness: float = Field(0.0, ge=0, description="k_r [N m/rad]")
    rolling_friction: float = Field(0.0, ge=0, description="μ_r [-]")

    @model_validator(mode="after")
    def _law(self):
        if self.law == "hertz" and (self.young is None or self.poisson is None):
            raise ValueError("law='hertz' needs young and poisson")
        if self.law == "luding":
            if self.unloading_kn is None or self.unloading_kn < self.kn:
                raise ValueError(f"law='luding' needs unloading_kn >= kn = {self.kn:g} "
                                 f"(got {self.unloading_kn})")
            if self.restitution is not None:
                raise ValueError("law='luding': give damping_ratio, not restitution (the "
                                 "plastic loading sets the restitution)")
        elif self.unloading_kn is not None or self.adhesion_kn or self.plastic_limit:
            raise ValueError(f"unloading_kn, adhesion_kn, plastic_limit: Luding's keys, "
                             f"not of law={self.law!r}")
        if self.damping_ratio is not None and self.restitution is not None:
            raise ValueError(f"damping_ratio={self.damping_ratio} and restitution="
                             f"{self.restitution}: give one of them, not both")
        return self


class CompactionContact(ContactLaw):
    """[sample.compaction_contact]: the compaction's contact law (its friction is
    ``sample.compaction_friction``)."""

    @model_validator(mode="before")
    @classmethod
    def _no_friction(cls, data):
        if isinstance(data, dict) and "friction" in data:
            raise ValueError(f"friction={data['friction']!r}: the compaction's friction is "
                             "sample.compaction_friction, not a key of compaction_contact")
        return data


class Sample(_Section):
    """[sample]: the packing (rectangle W × H; for the Brazilian test a disk of diameter W)."""

    width: float = Field(0.06, gt=0, description="sample width (Brazilian: diameter) [m]")
    height: float = Field(0.12, gt=0, description="sample height [m] (rectangle)")
    thickness: float = Field(1.0, gt=0, description="disk (cylinder) length t [m]")
    distribution: Literal["uniform", "lognormal", "list"] = "uniform"
    radius_min: float | None = Field(0.6e-3, gt=0, description="smallest radius [m]")
    radius_max: float | None = Field(1.0e-3, gt=0, description="largest radius [m]")
    radius_median: float | None = Field(None, gt=0, description="lognormal median [m]")
    radius_sigma: float | None = Field(None, ge=0, description="lognormal σ of ln R [-]")
    radii: list[Annotated[float, Field(gt=0)]] | None = Field(
        None, description="radii to draw from ('list') [m]")
    density: float = Field(2700.0, gt=0, description="particle density [kg/m³]")
    compaction_pressure: float = Field(2e5, gt=0, description="isotropic pressure [Pa]")
    compaction_friction: float = Field(0.0, ge=0, description="friction during compaction")
    compaction_porosity: float | None = Field(None, gt=0, lt=0.6, description="compact to "
                                              "this porosity instead of the pressure [-]")
    compaction_contact: CompactionContact | None = Field(
        None, description="the compaction's own contact law (default: the test's [contact]); "
        "given, a study of contact keys shares one packing per seed")

    @model_validator(mode="after")
    def _sizes(self):
        lo, hi = self.radius_min, self.radius_max
        if self.distribution == "uniform" and (lo is None or hi is None):
            raise ValueError("distribution='uniform' needs radius_min and radius_max")
        if self.distribution != "list" and lo is not None and hi is not None and hi < lo:
            raise ValueError(f"radius_max={hi} must be >= radius_min={lo}")
        if self.distribution == "lognormal":
            med, sig = self.radius_median, self.radius_sigma
            if med is None or sig is None:
                raise ValueError("distribution='lognormal' needs radius_median and "
                                 "radius_sigma")
            if not (lo or 0.0) <= med <= (hi or math.inf):
                raise ValueError(f"radius_median={med} must lie in [radius_min, radius_max] "
                                 f"= [{lo}, {hi}]")
            if sig > 0.0 and _lognormal_mass(med, sig, lo, hi) < 1e-3:
                raise ValueError(f"[radius_min, radius_max] = [{lo}, {hi}] keeps less than "
                                 f"0.1 % of the lognormal (median {med}, sigma {sig}): the "
                                 "truncated draw would not end")
        if self.distribution == "list" and not self.radii:
            raise ValueError("distribution='list' needs radii = [...]")
        return self

    def mean_disk_area(self) -> float:
        """π E[R²] [m²] of the size distribution (analytic; truncation ignored)."""
        if self.distribution == "uniform":
            lo, hi = self.radius_min, self.radius_max
            return math.pi * (lo * lo + lo * hi + hi * hi) / 3.0
        if self.distribution == "lognormal":
            area = math.pi * self.radius_median**2 * math.exp(
                min(2.0 * self.radius_sigma**2, 700.0))
            return area if self.radius_max is None else min(area, math.pi * self.radius_max**2)
        return math.pi * sum(r * r for r in self.radii) / len(self.radii)

    def size_kwargs(self) -> dict[str, Any]:
        if self.distribution == "uniform":
            return {"rmin": self.radius_min, "rmax": self.radius_max}
        if self.distribution == "lognormal":
            return {"median": self.radius_median, "sigma": self.radius_sigma,
                    "rmin": self.radius_min, "rmax": self.radius_max}
        return {"values": self.radii}


class Contact(ContactLaw):
    """[contact]: the contact law of touching disks without (or after) a bond."""

    match_hertz: bool = Field(False, description="law='linear' only: compact with Hertz "
                              "(young, poisson), the Hertz run's packing, then k_n = the "
                              "Hertz secant stiffness 4/3 E* sqrt(R̄* δ̄) at the packing's "
                              "mean overlap δ̄ [m] (scenarios.contact_match)")
    friction: float = Field(0.5, ge=0, description="Coulomb μ [-]")

    @model_validator(mode="after")
    def _match(self):
        if self.match_hertz:
            if self.law != "linear":
                raise ValueError(f"match_hertz=true with law={self.law!r}: allowed only with "
                                 "law='linear' (the linear law matched to Hertz)")
            if self.young is None or self.poisson is None:
                raise ValueError(f"match_hertz=true needs young and poisson (the Hertz law "
                                 f"matched; got young={self.young}, poisson={self.poisson})")
            if self.damping_ratio is not None:
                raise ValueError(f"match_hertz=true with damping_ratio={self.damping_ratio}: "
                                 "not allowed (the same ζ damps Hertz, on its tangent "
                                 "stiffness, and the linear law differently); give "
                                 "restitution, the same for both laws, or neither")
        return self


class Damage(_Section):
    softening_ratio: float = Field(ge=1, description="failure / onset load factor [-]")
    law: Literal["linear", "exponential"] = "linear"


class Plasticity(_Section):
    hardening: float = Field(0.0, ge=0, description="hardening modulus h [-]")
    ultimate: float = Field(float("inf"), ge=0, allow_inf_nan=True,
                            description="plastic measure at failure [-] (inf: never)")


class Bond(_Section):
    """[bond]: the cohesive bonds (eqs. 4-9 of the seed) made between touching disks."""

    kn: float | None = Field(1e8, gt=0, description="bond normal stiffness [N/m]")
    kt: float | None = Field(4e7, ge=0, description="bond tangential stiffness [N/m]")
    kr: float | None = Field(20.0, ge=0, description="bond rotational stiffness [N m/rad]")
    binder_young: float | None = Field(None, gt=0, description="binder modulus [Pa] "
                                       "(replaces kn, kt, kr: PFC parallel-bond style)")
    binder_poisson: float = Field(0.25, ge=0, le=0.5, description="binder ν [-]")
    width_ratio: float = Field(1.0, gt=0, description="binder width / min diameter [-]")
    damping_ratio: float = Field(0.1, ge=0, le=1, description="bond dashpots ζ [-]")
    criterion: Literal["paraboloid", "elliptic", "thresholds", "tension"] = "paraboloid"
    fn_c: float = Field(200.0, gt=0, description="tensile strength [N]")
    ft_c: float | None = Field(200.0, gt=0, description="shear strength [N]")
    m_c: float | None = Field(0.1, gt=0, description="moment strength [N m]")
    fc_c: float | None = Field(None, gt=0, description="compressive strength [N]")
    gap_ratio: float = Field(0.05, ge=0, description="bond pairs closer than R_i + R_j + "
                             "gap_ratio × mean diameter [-]")
    weibull_modulus: float = Field(6.0, ge=0, description="Weibull m of the strength "
                                   "scatter (0: equal strengths)")
    damage: Damage | None = None
    plasticity: Plasticity | None = None
    rebond: bool = False

    @model_validator(mode="after")
    def _criterion(self):
        need = {"paraboloid": ("ft_c", "m_c"), "elliptic": ("ft_c", "m_c"),
                "thresholds": ("ft_c", "m_c"), "tension": ()}[self.criterion]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"criterion='{self.criterion}' needs {missing}")
        if self.binder_young is None and None in (self.kn, self.kt, self.kr):
            raise ValueError("give kn, kt and kr, or binder_young")
        if self.damage is not None and self.plasticity is not None:
            raise ValueError("give [bond.damage] or [bond.plasticity], not both")
        return self


class Loading(_Section):
    """[loading]: the laboratory test and its control."""

    strain_rate: float = Field(0.25, gt=0, description="platen strain rate (periodic: the "
                               "cell's; simple_shear: the shear rate γ̇) [1/s]")
    max_strain: float = Field(0.02, gt=0, lt=0.5, description="stop at this axial strain [-]")
    stop_drop: float = Field(0.5, ge=0, le=1, description="stop once the stress fell by this "
                             "fraction of the peak after it (0: run to max_strain) [-]")
    ramp_strain: float = Field(2e-4, ge=0, description="strain over which the platen "
                               "velocity ramps up from 0 (avoids a shock) [-]")
    confining_stress: float = Field(1e5, ge=0, description="biaxial, periodic_biaxial: "
                                    "lateral stress σ3; simple_shear: normal stress σ_n "
                                    "[Pa]")
    servo_gain: float = Field(0.5, gt=0, le=1, description="biaxial: fraction of the stress "
                              "error corrected per control period [-]")
    platen_friction: float = Field(0.0, ge=0, description="platen / wall friction μ "
                                   "(uniaxial, biaxial) [-]")
    local_damping: float = Field(0.1, ge=0, lt=1, description="Cundall damping α [-]")
    safety: float = Field(0.2, gt=0, le=1, description="dt / critical time step [-]")
    grip_layers: float = Field(2.0, gt=0, description="tension: grip depth in max diameters")
    control_every: int = Field(125, ge=1, description="period of the boundary control "
                               "(platen ramp, servo) and of the peak and failure tracking, "
                               "on the steps that are its multiples; independent of "
                               "[output] [steps]")
    failure_drop: float = Field(0.2, gt=0, lt=1, description="failure: the first drop of "
                                "the load (biaxial: of q) by this fraction of its maximum "
                                "so far [-]")
    cell_control_every: int = Field(10, ge=1, description="periodic_biaxial, simple_shear: "
                                    "period of the cell's stress servo [steps]")
    arc_angle: float = Field(10.0, ge=1, le=30, description="brazilian: half-angle α of "
                             "the flattened loading arcs (ISRM: 2α ≈ 20°) [degrees]")


class Indenter(_Section):
    """[indenter]: the rigid indenter of ``test = "indentation"`` (a hardness test): pushed
    into the top of the sample at the centre, at v = loading.strain_rate × the sample's
    height (ramped over loading.ramp_strain), to ``depth``, then withdrawn until it leaves
    the sample."""

    shape: Literal["flat", "circle"] = Field("circle", description="a flat punch (a "
                                             "rectangle, sharp corners) or a circular "
                                             "(Brinell-like) indenter")
    size: float | None = Field(None, gt=0, description="punch width, or circle radius [m] "
                               "(default: a fifth of the sample width)")
    depth: float | None = Field(None, gt=0, description="largest penetration [m] (default: "
                                "two mean disk diameters)")
    friction: float = Field(0.0, ge=0, description="indenter / disk friction μ [-]")
    base_friction: float = Field(0.5, ge=0, description="friction μ of the base the sample "
                                 "rests on [-]")
    confined: bool = Field(True, description="smooth fixed walls along the sample's sides "
                             "(a sample held in a frame; false: free sides, which a small "
                             "sample splits and spreads)")


class Output(_Section):
    """[output]: what is written, and how often (in steps)."""

    every: int = Field(250, ge=1, description="history row period [steps] (rows on its "
                       "multiples; never changes the physics)")
    vtk_every: Annotated[int, Field(ge=0)] | Literal["auto"] = Field(
        "auto", description="VTK frame period [steps] (0: off; \"auto\": 20 to 42 frames "
        "evenly spaced through any test, a fine period thinned as the test goes on); a "
        "frame at t = 0 and at the end too")
    checkpoint_every: int = Field(10_000, ge=0, description="checkpoint period [steps] "
                                  "(0: off)")
    plots: bool = True


class Scenario(_Section):
    """A whole scenario file."""

    test: Literal["uniaxial", "tension", "brazilian", "biaxial", "periodic_biaxial",
                  "simple_shear", "indentation"] = "uniaxial"
    seed: int = Field(1, ge=0, description="seed of the packing and the strength scatter")
    threads: int | None = Field(None, ge=1,
                                description="numba threads (default: see bondem.parallel)")
    sample: Sample = Field(default_factory=Sample)
    contact: Contact = Field(default_factory=Contact)
    bond: Bond = Field(default_factory=Bond)
    loading: Loading = Field(default_factory=Loading)
    indenter: Indenter = Field(default_factory=Indenter)
    output: Output = Field(default_factory=Output)

    @model_validator(mode="after")
    def _feasible(self):
        # threads is checked against the machine when a run starts (a resumed run on a
        # smaller machine uses what it has: trajectories do not depend on it)
        s = self.sample
        if s.compaction_contact is not None and self.contact.match_hertz:
            raise ValueError("sample.compaction_contact with contact.match_hertz=true: give "
                             "one (match_hertz compacts with its Hertz twin's law)")
        height = s.width if self.test == "brazilian" else s.height
        sample_area = s.width * height
        area = s.mean_disk_area()
        n = PACKING_FRACTION * sample_area / area if area > 0 else math.inf
        if not n <= MAX_DISKS:
            raise ValueError(f"sample: width × height = {sample_area:.3g} m² holds about "
                             f"{n:.3g} disks of this size distribution; allowed at most "
                             f"{MAX_DISKS:.0e} (enlarge the radii or shrink the sample)")
        return self


def _lognormal_mass(median: float, sigma: float, lo: float | None, hi: float | None) -> float:
    """Probability that a lognormal radius falls in [lo, hi] (None: unbounded)."""
    def cdf(r):
        return 0.5 * (1.0 + math.erf(math.log(r / median) / (sigma * math.sqrt(2.0))))
    return (1.0 if hi is None else cdf(hi)) - (0.0 if lo is None else cdf(lo))


def _format_errors(source: str, err: ValidationError, cls=Scenario) -> str:
    lines = []
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"])
        if e["type"] == "extra_forbidden":
            section = cls
            for p in e["loc"][:-1]:
                fld = section.model_fields.get(str(p))
                ann = getattr(fld, "annotation", None)
                section = next((a for a in getattr(ann, "__args__", (ann,))
                                if isinstance(a, type) and issubclass(a, BaseModel)), None)
                if section is None:
                    break
            allowed = sorted(section.model_fields) if section else []
            close = difflib.get_close_matches(str(e["loc"][-1]), allowed, n=1, cutoff=0.6)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            lines.append(f"unknown key '{key}'{hint}; allowed here: {', '.join(allowed)}")
        else:
            value = e.get("input")
            msg = e["msg"]
            fld = _field(cls, e["loc"])
            desc = f" ({fld.description})" if fld is not None and fld.description else ""
            where = f"{key}={value!r}" if key and not isinstance(value, dict) else (
                key or "scenario")
            lines.append(f"{where}: {msg}{desc}")
    return f"{source}: " + "; ".join(lines)


def _field(cls, loc):
    section = cls
    fld = None
    for p in loc:
        if section is None or str(p) not in getattr(section, "model_fields", {}):
            return None
        fld = section.model_fields[str(p)]
        ann = fld.annotation
        section = next((a for a in getattr(ann, "__args__", (ann,))
                        if isinstance(a, type) and issubclass(a, BaseModel)), None)
    return fld


def parse_override(item: str) -> tuple[list[str], Any]:
    """``key.sub=value`` → (["key", "sub"], value), the value read as TOML (a bare word is
    a string)."""
    if not isinstance(item, str):
        raise BondemInputError(f"--set {item!r}: expected a 'key=value' string")
    if "=" not in item:
        raise BondemInputError(f"--set {item!r}: expected key=value (e.g. loading.max_strain"
                               "=0.01)")
    key, raw = item.split("=", 1)
    path = [k.strip() for k in key.strip().split(".")]
    if not all(path):
        raise BondemInputError(f"--set {item!r}: empty key")
    try:
        parsed = tomllib.loads(f"v = {raw.strip()}")
    except tomllib.TOMLDecodeError:
        parsed = {"v": raw.strip()}
    if list(parsed) != ["v"]:  # a line break smuggled in more keys
        raise BondemInputError(f"--set {item!r}: the value must be one TOML value")
    value = parsed["v"]
    return path, value


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Apply ``--set`` overrides to raw scenario data (validated afterwards)."""
    if isinstance(overrides, str | bytes) or not isinstance(overrides, list | tuple):
        raise BondemInputError(f"overrides={overrides!r:.80}: expected a list of 'key=value' "
                               "strings")
    for item in overrides:
        path, value = parse_override(item)
        d = data
        for k in path[:-1]:
            if not isinstance(d.setdefault(k, {}), dict):
                raise BondemInputError(f"--set {item!r}: '{k}' is not a section")
            d = d[k]
        d[path[-1]] = value
    return data


def validate(data: dict, source: str = "scenario") -> Scenario:
    """Validate raw scenario data; raises ``BondemInputError`` listing every problem."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as e:
        try:
            message = _format_errors(source, e)
        except Exception:  # noqa: BLE001 - never hide the validation error behind another
            message = f"{source}: {e}"
        raise BondemInputError(message) from None


def load(path: str | Path | None = None, overrides: list[str] | None = None) -> Scenario:
    """Read and validate a scenario file (None: the defaults), applying ``overrides``."""
    data: dict = {}
    source = "defaults"
    if path is not None:
        if not isinstance(path, str | Path):
            raise BondemInputError(f"path={path!r:.80}: expected the path of a TOML file")
        path = Path(path)
        source = str(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise BondemInputError(f"{path}: no such scenario file") from None
        except UnicodeDecodeError as e:
            raise BondemInputError(f"{path}: not a UTF-8 text file ({e})") from None
        except tomllib.TOMLDecodeError as e:
            raise BondemInputError(f"{path}: not valid TOML ({e})") from None
        except (OSError, ValueError) as e:  # a folder, no permission, a NUL in the name
            raise BondemInputError(f"{path}: cannot read the scenario file ({e})") from None
    data = apply_overrides(data, overrides or [])
    return validate(data, source)
