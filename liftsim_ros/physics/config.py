"""Installation and scenario files: YAML in, frozen validated dataclasses out.

Every key carries its SI unit in its name (``sheave_height_m``). A value is a
number or a string ``"<number> <unit>"`` whose unit must be the key's unit.
Unknown keys, missing keys, wrong types, wrong units and values outside their
rule are :class:`~liftsim_ros.errors.ConfigError` naming the dotted field, the
value and the rule.

Files are read strictly (:func:`read_yaml`): UTF-8 text only (no binary content, at most
:data:`MAX_CONFIG_BYTES`), valid YAML, no key twice in a mapping; each failure names the
file, the line and the rule. Masses, stiffnesses and sway amplitudes have plausibility
bounds (:data:`PLAUSIBLE`), so a unit slip (grams for kg, ``car_kg: 1`` and 400 zeros) is
an error rather than a silent, absurd model.

Two kinds of file exist: ``kind: lift`` (the 1:1 high-rise installation of the
thesis, Ch. 4/5) and ``kind: rig`` (the single-rope test rig of Ch. 3).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.clearances import Clearances, parse_clearances

#: unit suffix of a key -> accepted unit spellings in string values
_UNITS: dict[str, tuple[str, ...]] = {
    "_m": ("m",),
    "_kg": ("kg",),
    "_kg_m": ("kg/m",),
    "_n": ("N",),
    "_n_m": ("N/m",),
    "_m_s": ("m/s",),
    "_m_s2": ("m/s^2", "m/s2", "m/s²"),
    "_m_s3": ("m/s^3", "m/s3", "m/s³"),
    "_hz": ("Hz",),
    "_s": ("s",),
    "_rad": ("rad",),
}


#: the largest config file read, bytes (a config is a page of text)
MAX_CONFIG_BYTES = 4 * 1024 * 1024

#: plausibility bounds (inclusive upper limits, SI) on masses, stiffnesses and sway amplitudes;
#: a value above one is a typing or unit error, reported with the bound
PLAUSIBLE: dict[str, float] = {
    "car_kg": 1.0e5,  # the heaviest lift cars (incl. load) are ~ 20 t
    "comp_sheave_kg": 5.0e4,
    "counterweight_kg": 2.0e5,
    "end_mass_kg": 1.0e5,
    "mass_per_length_kg_m": 100.0,  # steel rope ~ 0.1-10 kg/m
    "axial_stiffness_n": 1.0e10,  # EA of a 40 mm rope ~ 1e8 N, of a large set ~ 1e9 N
    "stiffness_n_m": 1.0e9,  # guides, frames
    "amplitude_m": 5.0,  # top-floor sway of the tallest towers is ~ 1-2 m
    "rms_m": 3.0,
    "count": 64,  # ropes in one set
}


def _plausible(key: str) -> float:
    return PLAUSIBLE[key]


def _implausible(bound: float, unit: str) -> str:
    return f"implausible: must be <= {bound:g} {unit} (plausibility bound; a typing or unit error?)"


class _Section:
    """Reads one mapping of a config file and remembers which keys were used."""

    def __init__(self, data: object, path: str, source: str | None):
        if not isinstance(data, Mapping):
            raise ConfigError(path or "<root>", data, "must be a mapping of keys to values", source)
        self.data = data
        self.path = path
        self.source = source
        self.used: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.data

    def sub(self, key: str, default: Mapping[str, Any] | None = None) -> _Section:
        self.used.add(key)
        if key not in self.data:
            if default is None:
                raise ConfigError(self._name(key), None, "is required", self.source)
            return _Section(default, self._name(key), self.source)
        return _Section(self.data[key], self._name(key), self.source)

    def raw(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                raise ConfigError(self._name(key), None, "is required", self.source)
            return default
        return self.data[key]

    def num(
        self,
        key: str,
        default: float | None = None,
        *,
        gt: float | None = None,
        ge: float | None = None,
        le: float | None = None,
        lt: float | None = None,
        plausible: float | None = None,
    ) -> float:
        """A number with its rules; ``plausible``: an upper plausibility bound (see :data:`PLAUSIBLE`)."""
        name = self._name(key)
        value = self.raw(key, default if default is not None else ...)
        number = _parse_quantity(name, key, value, self.source)
        unit = next((_UNITS[s][0] for s in sorted(_UNITS, key=len, reverse=True) if key.endswith(s)), "")
        rules = [
            (gt is not None and not number > gt, f"must be > {gt}"),
            (ge is not None and not number >= ge, f"must be >= {ge}"),
            (le is not None and not number <= le, f"must be <= {le}"),
            (lt is not None and not number < lt, f"must be < {lt}"),
            (plausible is not None and not number <= plausible, _implausible(plausible or 0.0, unit)),
        ]
        for broken, rule in rules:
            if broken:
                raise ConfigError(name, value, rule, self.source)
        return number

    def integer(self, key: str, default: int | None = None, *, ge: int = 0, le: int | None = None) -> int:
        name = self._name(key)
        value = self.raw(key, default if default is not None else ...)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(name, value, "must be a whole number", self.source)
        if value < ge or (le is not None and value > le):
            hi = f" and <= {le}" if le is not None else ""
            raise ConfigError(name, value, f"must be >= {ge}{hi}", self.source)
        return value

    def choice(self, key: str, options: tuple[str, ...], default: str | None = None) -> str:
        value = self.raw(key, default if default is not None else ...)
        if value not in options:
            raise ConfigError(self._name(key), value, f"must be one of {', '.join(options)}", self.source)
        return str(value)

    def flag(self, key: str, default: bool) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise ConfigError(self._name(key), value, "must be true or false", self.source)
        return value

    def text(self, key: str, default: str) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str) or not value:
            raise ConfigError(self._name(key), value, "must be a non-empty string", self.source)
        return value

    def done(self) -> None:
        """Raise on keys nobody read: typos and wrong units (``height_ft``) end here."""
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            key = unknown[0]
            known = ", ".join(sorted(self.used)) or "none"
            raise ConfigError(self._name(str(key)), self.data[key], f"unknown key (known keys: {known})", self.source)


def _parse_quantity(name: str, key: str, value: object, source: str | None) -> float:
    if isinstance(value, bool):
        raise ConfigError(name, value, "must be a number", source)
    if isinstance(value, int | float):
        try:
            number = float(value)
        except OverflowError:  # an int of hundreds of digits
            raise ConfigError(name, _short(value), "out of range: must be a finite number", source) from None
    elif isinstance(value, str):
        parts = value.split()
        suffix = next((s for s in sorted(_UNITS, key=len, reverse=True) if key.endswith(s)), None)
        try:
            number = float(parts[0]) if len(parts) in (1, 2) else math.nan
        except ValueError:
            raise ConfigError(name, value, "must be a number", source) from None
        if len(parts) == 2:  # "<number> <unit>"
            if suffix is None:
                raise ConfigError(name, value, "this key takes a plain number", source)
            if parts[1] not in _UNITS[suffix]:
                raise ConfigError(name, value, f"wrong unit {parts[1]!r}: this key is in {_UNITS[suffix][0]}", source)
        elif len(parts) != 1:  # one part: YAML 1.1 reads 2.276e7 (no dot) as a string
            raise ConfigError(name, value, "must be a number or '<number> <unit>'", source)
    else:
        raise ConfigError(name, value, "must be a number", source)
    if not math.isfinite(number):
        raise ConfigError(name, value, "must be finite", source)
    return number


# ---------------------------------------------------------------------------
# installation
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class RopeSet:
    """Identical parallel ropes of one kind (suspension or compensating).

    ``axial_stiffness_one_rope_n`` is EA of one rope; the whole set is
    ``count * axial_stiffness_one_rope_n``.
    """

    count: int
    mass_per_length_kg_m: float
    axial_stiffness_one_rope_n: float
    lateral_damping_ratio: float
    # optional viscous damping of one rope on its absolute lateral velocity (building-fixed frame,
    # chord included), N·s/m per metre of rope: a constant c instead of / besides the modal ratio
    viscous_damping_n_s_m2: float = 0.0

    @property
    def axial_stiffness_set_n(self) -> float:
        return self.count * self.axial_stiffness_one_rope_n


@dataclass(frozen=True)
class LiftGeometry:
    """Shaft layout of a 1:1 installation (docs/model.md §1); heights from the bottom landing."""

    sheave_height_m: float
    travel_m: float
    comp_sheave_depth_m: float
    diverter_drop_m: float
    cw_offset_m: float


@dataclass(frozen=True)
class Guides:
    """Lateral car guides: springs to the building at the car's height."""

    in_plane_stiffness_n_m: float
    out_of_plane_stiffness_n_m: float
    damping_ratio: float


@dataclass(frozen=True)
class Building:
    height_m: float
    mode_shape: str


@dataclass(frozen=True)
class LiftInstallation:
    name: str
    gravity_m_s2: float
    geometry: LiftGeometry
    suspension: RopeSet
    compensating: RopeSet
    car_kg: float
    comp_sheave_kg: float
    counterweight_kg: float
    vertical_damping_ratio: float
    guides: Guides
    building: Building
    floors_m: tuple[float, ...]
    clearances: Clearances | None = None  # None when not configured


@dataclass(frozen=True)
class RigInstallation:
    """Single rope of the Ch. 3 rig: top end excited, bottom end mass on a lateral spring."""

    name: str
    gravity_m_s2: float
    length_m: float
    mass_per_length_kg_m: float
    axial_stiffness_n: float
    damping_ratio_in_plane: float
    damping_ratio_out_of_plane: float
    end_mass_kg: float
    frame_stiffness_in_plane_n_m: float
    longitudinal_damping_ratio: float


# ---------------------------------------------------------------------------
# scenario
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ModelOptions:
    """Model switches. ``guides``: 'auto' (on when parked, off while travelling), 'on', 'off'.

    ``slack``: what happens when a rope's total tension reaches zero: 'clip'
    (default: the rope goes slack, it carries no compression) or 'error'
    (stop with a SlackRopeError naming the section).

    ``vertical_model``: 'thesis' (car, compensating sheave and counterweight
    masses) or 'seed001' (the seed-001 vertical structure coupled to the rope
    model, :mod:`liftsim_ros.physics.coupled_vertical`), whose parameters are
    read from the YAML file ``vertical_config`` (relative paths are taken from
    the case file's directory). With seed001, ``vertical_drive`` is how the
    traction sheave follows the profile: 'held' (brake / stiff position loop,
    default), 'free' or 'speed_controller' (PI loop; gains
    ``speed_controller_kp_nm_s_per_m`` and ``speed_controller_ki_nm_per_m``,
    by default tuned to ``speed_controller_bandwidth_hz``). ``lateral_falls``
    (n:1 roping only): 'all' (default) models every fall of each sling as a
    lateral section sharing the sling's tension; 'sheave' only the falls over
    the traction sheave (the others stretch with the sling but do not swing).
    ``vertical_safety_gear``: engage seed 001's buffer / safety-gear element
    on the car frame (a parked car; default false).
    """

    n_modes: int = 4
    guides: str = "auto"
    nonlinear: bool = True
    vertical: bool = True
    slack: str = "clip"
    vertical_model: str = "thesis"
    vertical_config: str | None = None
    vertical_drive: str = "held"
    lateral_falls: str = "all"
    vertical_safety_gear: bool = False
    speed_controller_bandwidth_hz: float = 1.5
    speed_controller_kp_nm_s_per_m: float | None = None
    speed_controller_ki_nm_per_m: float | None = None


@dataclass(frozen=True)
class Harmonic:
    amplitude_m: float
    freq_hz: float


@dataclass(frozen=True)
class SwaySpec:
    """Building sway source. kind: harmonic | stochastic | none."""

    kind: str
    in_plane: Harmonic = Harmonic(0.0, 0.3)
    out_of_plane: Harmonic = Harmonic(0.0, 0.25)
    damping_ratio: float = 0.015
    rms_in_plane_m: float = 0.0
    rms_out_of_plane_m: float = 0.0
    seed: int = 0
    spectrum: str = "davenport"


@dataclass(frozen=True)
class DriveSpec:
    v_max_m_s: float
    a_max_m_s2: float
    j_max_m_s3: float


@dataclass(frozen=True)
class TripSpec:
    """kind: trip (start -> target), round_trip (start -> target -> start), stationary."""

    kind: str
    start_m: float = 0.0
    target_m: float = 0.0
    dwell_s: float = 0.0
    car_height_m: float = 0.0


@dataclass(frozen=True)
class LiftScenario:
    model: ModelOptions
    sway: SwaySpec
    drive: DriveSpec
    trip: TripSpec
    duration_s: float | None = None


@dataclass(frozen=True)
class RigScenario:
    model: ModelOptions
    excitation_in_plane: Harmonic
    excitation_out_of_plane: Harmonic
    duration_s: float


@dataclass(frozen=True)
class LiftCase:
    installation: LiftInstallation
    scenario: LiftScenario
    source: str | None = None
    kind: str = field(default="lift", init=False)

    def with_options(self, **changes: Any) -> LiftCase:
        """A copy with model options changed, e.g. ``case.with_options(n_modes=8)``."""
        return replace(self, scenario=replace(self.scenario, model=replace(self.scenario.model, **changes)))


@dataclass(frozen=True)
class RigCase:
    installation: RigInstallation
    scenario: RigScenario
    source: str | None = None
    kind: str = field(default="rig", init=False)


Case = LiftCase | RigCase


# ---------------------------------------------------------------------------
# parsing
# ---------------------------------------------------------------------------


def _short(value: object) -> object:
    """A value for an error message: huge numbers and long strings cut to a readable length."""
    text = value if isinstance(value, str) else repr(value)
    return value if len(text) <= 60 else f"{text[:24]}...({len(text)} characters)...{text[-8:]}"


def _rope_set(sec: _Section) -> RopeSet:
    count = sec.integer("count", ge=1, le=int(_plausible("count")))
    mass = sec.num("mass_per_length_kg_m", gt=0.0, plausible=_plausible("mass_per_length_kg_m"))
    ea = sec.num("axial_stiffness_n", gt=0.0, plausible=_plausible("axial_stiffness_n"))
    basis = sec.choice("axial_stiffness_of", ("one_rope", "rope_set"))
    zeta = sec.num("lateral_damping_ratio", 0.01, ge=0.0, lt=1.0)
    visc = sec.num("viscous_damping_n_s_m2", 0.0, ge=0.0, le=1.0e4)
    sec.done()
    return RopeSet(count, mass, ea / count if basis == "rope_set" else ea, zeta, visc)


def _harmonic(sec: _Section) -> Harmonic:
    amp = sec.num("amplitude_m", ge=0.0, plausible=_plausible("amplitude_m"))
    freq = sec.num("freq_hz", gt=0.0, le=50.0)
    sec.done()
    return Harmonic(amp, freq)


def _model(sec: _Section) -> ModelOptions:
    opts = ModelOptions(
        n_modes=sec.integer("n_modes", 4, ge=1, le=32),
        guides=sec.choice("guides", ("auto", "on", "off"), "auto"),
        nonlinear=sec.flag("nonlinear", True),
        vertical=sec.flag("vertical", True),
        slack=sec.choice("slack", ("clip", "error"), "clip"),
        vertical_model=sec.choice("vertical_model", ("thesis", "seed001"), "thesis"),
        vertical_config=_vertical_config(sec),
        vertical_drive=sec.choice("vertical_drive", ("held", "free", "speed_controller"), "held"),
        lateral_falls=sec.choice("lateral_falls", ("all", "sheave"), "all"),
        vertical_safety_gear=sec.flag("vertical_safety_gear", False),
        speed_controller_bandwidth_hz=sec.num("speed_controller_bandwidth_hz", 1.5, gt=0.0, le=50.0),
        speed_controller_kp_nm_s_per_m=(
            sec.num("speed_controller_kp_nm_s_per_m", ge=0.0) if sec.has("speed_controller_kp_nm_s_per_m") else None
        ),
        speed_controller_ki_nm_per_m=(
            sec.num("speed_controller_ki_nm_per_m", ge=0.0) if sec.has("speed_controller_ki_nm_per_m") else None
        ),
    )
    if opts.vertical_model == "seed001" and opts.vertical_config is None:
        raise ConfigError(sec._name("vertical_config"), None, "is required when vertical_model is seed001", sec.source)
    seed_only = (
        "vertical_drive",
        "speed_controller_bandwidth_hz",
        "speed_controller_kp_nm_s_per_m",
        "speed_controller_ki_nm_per_m",
        "vertical_safety_gear",
    )
    for key in seed_only:
        if opts.vertical_model != "seed001" and sec.has(key):
            raise ConfigError(sec._name(key), sec.raw(key, None), "needs vertical_model: seed001", sec.source)
    sec.done()
    return opts


def _vertical_config(sec: _Section) -> str | None:
    """The seed-001 vertical YAML: resolved against the case file's directory and checked to load."""
    raw = sec.raw("vertical_config", None)
    if raw is None:
        return None
    if not isinstance(raw, str) or not raw:
        raise ConfigError(sec._name("vertical_config"), raw, "must be a non-empty string (a YAML path)", sec.source)
    path = Path(raw)
    if not path.is_absolute() and sec.source is not None and Path(sec.source).is_file():
        path = Path(sec.source).resolve().parent / path
    from liftsim_ros.physics.vertical_nroping import load_vertical_params

    if not path.is_file():
        raise ConfigError(sec._name("vertical_config"), raw, "cannot be read (no such file)", sec.source)
    try:
        load_vertical_params(path)
    except OSError as exc:
        raise ConfigError(sec._name("vertical_config"), raw, f"cannot be read ({exc.strerror})", sec.source) from None
    return str(path)


def _lift_installation(sec: _Section) -> LiftInstallation:
    name = sec.text("name", "lift")
    g = sec.num("gravity_m_s2", 9.81, gt=0.0)
    gs = sec.sub("geometry")
    geo = LiftGeometry(
        sheave_height_m=gs.num("sheave_height_m", gt=0.0),
        travel_m=gs.num("travel_m", gt=0.0),
        comp_sheave_depth_m=gs.num("comp_sheave_depth_m", gt=0.0),
        diverter_drop_m=gs.num("diverter_drop_m", ge=0.0),
        cw_offset_m=gs.num("cw_offset_m", 0.0),
    )
    gs.done()
    # lengths must close: every section keeps a positive length over the travel
    top_cw = geo.travel_m + geo.cw_offset_m  # z_cw with the car at the bottom
    if geo.travel_m >= geo.sheave_height_m:
        raise ConfigError(
            f"{gs.path}.travel_m",
            geo.travel_m,
            f"must be below sheave_height_m = {geo.sheave_height_m} (L1 = h0 - ht > 0 at the top landing)",
            sec.source,
        )
    if top_cw >= geo.sheave_height_m - geo.diverter_drop_m:
        raise ConfigError(
            f"{gs.path}.cw_offset_m",
            geo.cw_offset_m,
            "puts the counterweight at or above the diverter pulley with the car at the bottom "
            f"(L4 = h0 - b2 - z_cw = {geo.sheave_height_m - geo.diverter_drop_m - top_cw:.3f} m must be > 0)",
            sec.source,
        )
    if geo.cw_offset_m + geo.comp_sheave_depth_m <= 0.0:
        raise ConfigError(
            f"{gs.path}.cw_offset_m",
            geo.cw_offset_m,
            "puts the counterweight at or below the compensating sheave with the car at the top "
            "(L3 = z_cw + b1 must be > 0)",
            sec.source,
        )
    susp = _rope_set(sec.sub("suspension_ropes"))
    comp = _rope_set(sec.sub("compensating_ropes"))
    ms = sec.sub("masses")
    car = ms.num("car_kg", gt=0.0, plausible=_plausible("car_kg"))
    cs = ms.num("comp_sheave_kg", gt=0.0, plausible=_plausible("comp_sheave_kg"))
    cw = ms.num("counterweight_kg", gt=0.0, plausible=_plausible("counterweight_kg"))
    zeta_v = ms.num("vertical_damping_ratio", 0.3, ge=0.0, lt=2.0)
    ms.done()
    gds = sec.sub("guides")
    guides = Guides(
        gds.num("in_plane_stiffness_n_m", ge=0.0, plausible=_plausible("stiffness_n_m")),
        gds.num("out_of_plane_stiffness_n_m", ge=0.0, plausible=_plausible("stiffness_n_m")),
        gds.num("damping_ratio", 0.0, ge=0.0, lt=2.0),
    )
    gds.done()
    bs = sec.sub("building", {"height_m": geo.sheave_height_m})
    building = Building(bs.num("height_m", gt=0.0), bs.choice("mode_shape", ("cubic", "euler_bernoulli"), "cubic"))
    bs.done()
    if building.height_m < geo.sheave_height_m - 1e-9:
        raise ConfigError(
            f"{bs.path}.height_m",
            building.height_m,
            f"must be >= sheave_height_m = {geo.sheave_height_m} (the machine room tops the mode shape)",
            sec.source,
        )
    floors_raw = sec.raw("floors_m", [0.0, geo.travel_m])
    if not isinstance(floors_raw, list) or len(floors_raw) < 2:
        raise ConfigError(sec._name("floors_m"), floors_raw, "must be a list of at least two heights in m", sec.source)
    floors = tuple(
        _parse_quantity(f"{sec._name('floors_m')}[{i}]", "floors_m", v, sec.source) for i, v in enumerate(floors_raw)
    )
    for i, z in enumerate(floors):
        if not 0.0 <= z <= geo.travel_m:
            raise ConfigError(
                f"{sec._name('floors_m')}[{i}]",
                z,
                f"car outside the shaft: must be in [0, {geo.travel_m}] m",
                sec.source,
            )
        if i and z <= floors[i - 1]:
            raise ConfigError(f"{sec._name('floors_m')}[{i}]", z, "floor heights must increase", sec.source)
    clearances = None
    if sec.has("clearances"):
        clearances = parse_clearances(sec.raw("clearances"), sec._name("clearances"), sec.source)
    sec.done()
    return LiftInstallation(name, g, geo, susp, comp, car, cs, cw, zeta_v, guides, building, floors, clearances)


def _sway(sec: _Section) -> SwaySpec:
    kind = sec.choice("kind", ("harmonic", "stochastic", "none"))
    if kind == "harmonic":
        spec = SwaySpec(kind, _harmonic(sec.sub("in_plane")), _harmonic(sec.sub("out_of_plane")))
    elif kind == "stochastic":
        spec = SwaySpec(
            kind,
            in_plane=Harmonic(0.0, sec.num("freq_in_plane_hz", gt=0.0)),
            out_of_plane=Harmonic(0.0, sec.num("freq_out_of_plane_hz", gt=0.0)),
            damping_ratio=sec.num("damping_ratio", 0.015, gt=0.0, lt=1.0),
            rms_in_plane_m=sec.num("rms_in_plane_m", ge=0.0, plausible=_plausible("rms_m")),
            rms_out_of_plane_m=sec.num("rms_out_of_plane_m", ge=0.0, plausible=_plausible("rms_m")),
            seed=sec.integer("seed", 0),
            spectrum=sec.choice("spectrum", ("davenport", "kaimal", "vortex"), "davenport"),
        )
    else:
        spec = SwaySpec(kind)
    sec.done()
    return spec


def _lift_scenario(sec: _Section, inst: LiftInstallation) -> LiftScenario:
    model = _model(sec.sub("model", {}))
    sway = _sway(sec.sub("sway"))
    ds = sec.sub("drive")
    drive = DriveSpec(
        ds.num("v_max_m_s", gt=0.0, le=25.0),
        ds.num("a_max_m_s2", gt=0.0, le=5.0),
        ds.num("j_max_m_s3", gt=0.0, le=20.0),
    )
    ds.done()
    ts = sec.sub("trip")
    kind = ts.choice("kind", ("trip", "round_trip", "stationary"))
    travel = inst.geometry.travel_m
    rule = f"car outside the shaft: must be in [0, {travel}] m"
    if kind == "stationary":
        h = ts.num("car_height_m")
        if not 0.0 <= h <= travel:
            raise ConfigError(f"{ts.path}.car_height_m", h, rule, sec.source)
        trip = TripSpec(kind, car_height_m=h, start_m=h, target_m=h)
    else:
        start = ts.num("start_m")
        target = ts.num("target_m")
        for key, v in (("start_m", start), ("target_m", target)):
            if not 0.0 <= v <= travel:
                raise ConfigError(f"{ts.path}.{key}", v, rule, sec.source)
        if start == target:
            raise ConfigError(f"{ts.path}.target_m", target, "must differ from start_m for a trip", sec.source)
        trip = TripSpec(kind, start_m=start, target_m=target, dwell_s=ts.num("dwell_s", 0.0, ge=0.0))
    ts.done()
    duration = sec.num("duration_s", gt=0.0) if sec.has("duration_s") else None
    sec.done()
    return LiftScenario(model, sway, drive, trip, duration)


def _rig(root: _Section) -> RigCase:
    sec = root.sub("installation")
    rs = sec.sub("rope")
    inst = RigInstallation(
        name=sec.text("name", "rig"),
        gravity_m_s2=sec.num("gravity_m_s2", 9.81, gt=0.0),
        length_m=rs.num("length_m", gt=0.0),
        mass_per_length_kg_m=rs.num("mass_per_length_kg_m", gt=0.0, plausible=_plausible("mass_per_length_kg_m")),
        axial_stiffness_n=rs.num("axial_stiffness_n", gt=0.0, plausible=_plausible("axial_stiffness_n")),
        damping_ratio_in_plane=rs.num("damping_ratio_in_plane", 0.01, ge=0.0, lt=1.0),
        damping_ratio_out_of_plane=rs.num("damping_ratio_out_of_plane", 0.01, ge=0.0, lt=1.0),
        end_mass_kg=sec.num("end_mass_kg", gt=0.0, plausible=_plausible("end_mass_kg")),
        frame_stiffness_in_plane_n_m=sec.num(
            "frame_stiffness_in_plane_n_m", ge=0.0, plausible=_plausible("stiffness_n_m")
        ),
        longitudinal_damping_ratio=sec.num("longitudinal_damping_ratio", 1.0, ge=0.0, le=5.0),
    )
    rs.done()
    sec.done()
    sc = root.sub("scenario")
    model = _model(sc.sub("model", {}))
    ex = sc.sub("excitation")
    scen = RigScenario(
        model, _harmonic(ex.sub("in_plane")), _harmonic(ex.sub("out_of_plane")), sc.num("duration_s", gt=0.0)
    )
    ex.done()
    sc.done()
    root.done()
    return RigCase(inst, scen, root.source)


def parse_case(data: object, source: str | None = None) -> Case:
    """Validate a parsed YAML document and build the case it describes."""
    root = _Section(data, "", source)
    kind = root.choice("kind", ("lift", "rig"))
    if kind == "rig":
        return _rig(root)
    inst = _lift_installation(root.sub("installation"))
    scen = _lift_scenario(root.sub("scenario"), inst)
    root.done()
    return LiftCase(inst, scen, source)


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (YAML 1.2 forbids it;
    PyYAML would silently keep the last) and reports over-long integers with their line."""


class _YamlRuleError(Exception):
    def __init__(self, line: int, value: object, rule: str):
        super().__init__(rule)
        self.line, self.value, self.rule = line, value, rule


def _construct_strict_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> Any:
    seen: dict[object, int] = {}
    for key_node, _value_node in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        key = loader.construct_object(key_node, deep=True)
        try:
            first = seen.get(key)
        except TypeError:  # unhashable key: PyYAML reports it itself
            continue
        line = key_node.start_mark.line + 1
        if first is not None:
            raise _YamlRuleError(
                line, key, f"duplicate key (first given at line {first}); each key may appear once in a mapping"
            )
        seen[key] = line
    return loader.construct_mapping(node, deep=deep)


def _construct_strict_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> Any:
    try:
        return loader.construct_yaml_int(node)
    except ValueError:  # more digits than int() takes
        raise _YamlRuleError(node.start_mark.line + 1, _short(node.value), "integer too long to be a number") from None


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_strict_mapping)
_StrictLoader.add_constructor("tag:yaml.org,2002:int", _construct_strict_int)

#: characters YAML text may not hold (C0 controls but tab, LF and CR; DEL; C1 but NEL)
_NOT_TEXT = {c for c in range(0x20) if c not in (0x09, 0x0A, 0x0D)} | {0x7F} | (set(range(0x80, 0xA0)) - {0x85})


def read_yaml(path: str | Path, max_bytes: int = MAX_CONFIG_BYTES) -> Any:
    """Parse a YAML config file strictly; every failure is a ConfigError naming the file and line.

    Rules: readable, at most ``max_bytes``, UTF-8 text (no NUL or other control characters:
    a binary file is refused), valid YAML, no duplicate key in any mapping.
    """
    p = Path(path)
    source = str(p)
    try:
        with p.open("rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError("path", source, f"cannot be read ({exc.strerror})") from None
    if len(data) > max_bytes:
        raise ConfigError("size", f"> {max_bytes} bytes", f"too large for a config file (at most {max_bytes})", source)
    nul = data.find(b"\x00")
    if nul >= 0:
        nul_line = data.count(b"\n", 0, nul) + 1
        raise ConfigError(
            f"line {nul_line}", "NUL byte",
            "binary content: a config file is UTF-8 YAML text", source,
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError(
            f"line {line}", data[exc.start : exc.start + 4],
            f"not UTF-8 text (byte 0x{data[exc.start]:02x} at column {col}); config files are UTF-8 YAML", source,
        ) from None
    if text.startswith("\ufeff"):
        text = text[1:]
    bad = next((i for i, ch in enumerate(text) if ord(ch) in _NOT_TEXT), None)
    if bad is not None:
        line = text.count("\n", 0, bad) + 1
        col = bad - (text.rfind("\n", 0, bad) + 1) + 1
        raise ConfigError(
            f"line {line}", f"U+{ord(text[bad]):04X}",
            f"binary content: control character at column {col}; a config file is YAML text", source,
        )
    try:
        return yaml.load(text, Loader=_StrictLoader)  # a SafeLoader subclass
    except _YamlRuleError as exc:
        raise ConfigError(f"line {exc.line}", exc.value, exc.rule, source) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}" if mark is not None else "yaml"
        what = " ".join(str(x) for x in (exc.context, exc.problem) if x)
        raise ConfigError(where, _line_text(text, mark), f"not valid YAML ({what})", source) from None
    except yaml.YAMLError as exc:
        raise ConfigError("yaml", source, f"not valid YAML ({exc})", source) from None
    except RecursionError:
        raise ConfigError("yaml", source, "nested too deeply to be a config file", source) from None


def _line_text(text: str, mark: Any) -> str:
    if mark is None:
        return ""
    lines = text.splitlines()
    line = lines[mark.line] if 0 <= mark.line < len(lines) else ""
    return line if len(line) <= 60 else line[:57] + "..."


def load_case(path: str | Path) -> Case:
    """Read and validate an installation + scenario YAML file (read strictly, :func:`read_yaml`)."""
    return parse_case(read_yaml(path), str(Path(path)))


def load_lift_case(path: str | Path) -> LiftCase:
    case = load_case(path)
    if not isinstance(case, LiftCase):
        raise ConfigError("kind", case.kind, "this command needs a 'lift' installation", str(path))
    return case


def default_case_path() -> Path:
    """The embedded default: the thesis high-rise case shipped inside the package."""
    return Path(__file__).resolve().parent.parent / "data" / "highrise.yaml"
