"""pfclab from Python: PFC-based control of friction-induced instabilities in drive systems.

The same library as the ``pfclab`` command, called in-process. Results are dataclasses of
numpy arrays and floats whose names are the keys of the command's JSON
(``pfclab analyze --json``, ``pfclab run --json``) and the names of the signals
(``omega_0``, ``omega_L``, ...).

Units: times in s, speeds in rad/s, torques in N m, slopes k_fr in N m s, frequencies in
rad/s, gains k of the lambda-tracking law in N m s/rad.

    >>> import pfclab
    >>> s = pfclab.Scenario.load("paper")
    >>> a = pfclab.analyze(s)
    >>> a.thresholds.k_star_full > a.thresholds.k_star_reduced
    True

Long calls release the GIL (two threads use two cores) and stop on Ctrl+C. Bad input
raises ``ValueError`` with the command's message; a computation that cannot be done raises
:class:`PfclabError`.
"""

from __future__ import annotations

import csv as _csv
import io as _io
import os as _os
from dataclasses import dataclass, field
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import PfclabError

__version__: str = _native.__version__

#: The verdict words, from "works as intended" to "left the bound".
VERDICTS: Tuple[str, ...] = tuple(_native.VERDICTS)

#: The signals of a run, in the order of the command's CSV columns (after ``t``).
SIGNALS: Tuple[str, ...] = ("r", "y_r", "omega_0", "omega_L", "ytilde", "e", "u", "k")

__all__ = [
    "Analysis",
    "Aspr",
    "AsprCheck",
    "Atlas",
    "Bode",
    "Case",
    "ControlModels",
    "Pfc",
    "PfclabError",
    "Reduced",
    "RunResult",
    "SIGNALS",
    "Scenario",
    "Section",
    "StepMetrics",
    "Thresholds",
    "VERDICTS",
    "Verdict",
    "analyze",
    "atlas",
    "has_rerun",
    "record",
    "run",
    "scenarios",
]

PathLike = Union[str, "_os.PathLike[str]"]
_NativeScenario = _native.Scenario


# ---------------------------------------------------------------------------------------
# Scenario


def _key(name: str) -> str:
    """A Python attribute name as a scenario key: ``lambda_`` is the key ``lambda``."""
    return name[:-1] if name.endswith("_") and not name.startswith("_") else name


class Section:
    """A table of a scenario (``s.plant``, ``s.friction``, ...). Reading an attribute gives
    the key's value (None for an optional key that is unset); setting one checks the whole
    scenario as the command checks a file, and raises ``ValueError`` naming the key if it
    is refused (the scenario is then unchanged). Keys that are Python keywords take a
    trailing underscore (``s.controller.lambda_``) or item access
    (``s.controller["lambda"]``)."""

    __slots__ = ("_scenario", "_path")
    _scenario: "Scenario"
    _path: Tuple[str, ...]

    def __init__(self, scenario: "Scenario", path: Tuple[str, ...]) -> None:
        object.__setattr__(self, "_scenario", scenario)
        object.__setattr__(self, "_path", path)

    def _get(self, key: str) -> Any:
        v = self._scenario._native.get(list(self._path) + [key])
        return Section(self._scenario, self._path + (key,)) if isinstance(v, dict) else v

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        try:
            return self._get(_key(name))
        except KeyError as e:
            raise AttributeError(str(e.args[0]) if e.args else name) from None

    def __setattr__(self, name: str, value: Any) -> None:
        self._scenario._native.set(list(self._path) + [_key(name)], value)

    def __getitem__(self, key: str) -> Any:
        return self._get(key)

    def __setitem__(self, key: str, value: Any) -> None:
        self._scenario._native.set(list(self._path) + [key], value)

    def __delattr__(self, name: str) -> None:
        self._scenario._native.unset(list(self._path) + [_key(name)])

    def keys(self) -> List[str]:
        """The keys of this table."""
        return self._scenario._native.keys(list(self._path))

    def to_dict(self) -> Dict[str, Any]:
        """The table as a dict (a copy)."""
        d: Dict[str, Any] = self._scenario._native.get(list(self._path))
        return d

    def __dir__(self) -> List[str]:
        return sorted(set(self.keys()) | {"keys", "to_dict"})

    def __iter__(self) -> Iterator[str]:
        return iter(self.keys())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Section):
            return self.to_dict() == other.to_dict()
        if isinstance(other, Mapping):
            return self.to_dict() == dict(other)
        return NotImplemented

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items())
        return f"<{'.'.join(self._path)}: {inner}>"


class Scenario:
    """A scenario: the plant, friction, design, controller, analysis ranges, reference,
    noise, cases and simulation settings (the TOML format that ``pfclab scenarios`` lists).

    Tables are attributes (``s.plant.J2 = 1800.0``); so are the top-level keys (``s.name``,
    ``s.description``, ``s.paper_run``) and the lists of tables ``s.case`` and
    ``s.disturbance`` (lists of dicts: read them, change the copy, and assign it back).
    Every change is validated as the command validates a file.
    """

    __slots__ = ("_native",)
    _native: _NativeScenario

    def __init__(self, native: _NativeScenario) -> None:
        object.__setattr__(self, "_native", native)

    @classmethod
    def load(cls, name_or_path: PathLike) -> "Scenario":
        """A bundled scenario by name (``pfclab.scenarios()``), or a TOML file. As the
        command resolves it: an existing path, then ``./scenarios/NAME.toml``, then a
        bundled name."""
        return cls(_native.Scenario.load(_os.fspath(name_or_path)))

    @classmethod
    def from_toml(cls, text: str, origin: str = "scenario.toml") -> "Scenario":
        """A scenario from TOML text; ``origin`` names it in errors and gives the name
        when the text has none."""
        return cls(_native.Scenario.from_toml(text, origin))

    @classmethod
    def paper(cls) -> "Scenario":
        """The paper's nominal design (the bundled ``paper`` scenario)."""
        return cls.load("paper")

    def to_toml(self) -> str:
        """The scenario as TOML, every key written out (``from_toml`` reads it back)."""
        return self._native.to_toml()

    def to_dict(self) -> Dict[str, Any]:
        """The scenario as nested dicts (None where an optional key is unset)."""
        d: Dict[str, Any] = self._native.get([])
        return d

    def keys(self) -> List[str]:
        """The top-level keys."""
        return self._native.keys([])

    def update(self, changes: Mapping[str, Any]) -> None:
        """Several changes at once as a nested dict, checked together, e.g.
        ``s.update({"sim": {"t_end": 20.0, "t_out": 0.01}})``."""
        self._native.update(dict(changes))

    def copy(self) -> "Scenario":
        """An independent copy."""
        return Scenario(self._native.copy())

    __copy__ = copy

    def __deepcopy__(self, memo: Any) -> "Scenario":
        return self.copy()

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        key = _key(name)
        try:
            v = self._native.get([key])
        except KeyError:
            raise AttributeError(f"a scenario has no key {key!r}") from None
        return Section(self, (key,)) if isinstance(v, dict) else v

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, Section):
            value = value.to_dict()
        self._native.set([_key(name)], value)

    def __getitem__(self, key: str) -> Any:
        return self.__getattr__(key)

    def __setitem__(self, key: str, value: Any) -> None:
        self._native.set([key], value)

    def __dir__(self) -> List[str]:
        return sorted(set(self.keys()) | {"copy", "keys", "load", "from_toml", "paper", "to_dict", "to_toml", "update"})

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scenario) and self._native == other._native

    def __reduce__(self) -> Any:
        return (Scenario.from_toml, (self.to_toml(), f"{self.name}.toml"))

    def __repr__(self) -> str:
        return f"<pfclab.Scenario {self.name!r}: {self.description}>"


def scenarios() -> Dict[str, str]:
    """The scenarios on offer, name -> description: the bundled ones and the files of
    ``./scenarios/``, as ``pfclab scenarios`` lists them."""
    return dict(_native.scenarios())


def _scenario(s: Union[Scenario, str, "_os.PathLike[str]"]) -> "_native.Scenario":
    if isinstance(s, Scenario):
        return s._native
    if isinstance(s, (str, _os.PathLike)):
        return _native.Scenario.load(_os.fspath(s))
    raise TypeError(f"give a pfclab.Scenario, a scenario name or a path, not {type(s).__name__}")


# ---------------------------------------------------------------------------------------
# analyze


def _complex(pairs: Optional[Sequence[Sequence[float]]]) -> np.ndarray:
    """[[re, im], ...] (the JSON form) as a complex128 array."""
    if not pairs:
        return np.zeros(0, dtype=complex)
    a = np.asarray(pairs, dtype=float)
    z: np.ndarray = a[:, 0] + 1j * a[:, 1]
    return z


def _intervals(v: Optional[Sequence[Sequence[float]]]) -> np.ndarray:
    """[[lo, hi], ...] as an (m, 2) float array."""
    return np.asarray(v, dtype=float).reshape(-1, 2) if v else np.zeros((0, 2))


def _array(v: Optional[Sequence[float]]) -> np.ndarray:
    return np.asarray(v if v is not None else [], dtype=float)


@dataclass(frozen=True)
class Reduced:
    """The modal truncation P_r of the plant (order ``order``): numerator and denominator
    (highest power first), poles and zeros."""

    order: int
    num: np.ndarray
    den: np.ndarray
    poles: np.ndarray
    zeros: np.ndarray


@dataclass(frozen=True)
class Pfc:
    """The parallel feedforward compensator F(s) = num(s)/den(s) of (20) (highest power
    first), its poles and zeros, the L_d it was made for, and its numerical checks."""

    num: np.ndarray
    den: np.ndarray
    gain: float
    poles: np.ndarray
    zeros: np.ndarray
    ld: np.ndarray
    f0: float
    residual: float
    sylvester_cond: float
    extra: Dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class AsprCheck:
    """ASPR check of an augmented plant P + F: relative degree, high-frequency gain,
    minimum phase, and its zeros."""

    aspr: bool
    hf_gain: float
    minimum_phase: bool
    relative_degree: Optional[int]
    zeros: np.ndarray
    extra: Dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Aspr:
    """The ASPR results of the augmented plant: with the reduced P_r (the design's) and the
    full-order P (the JSON object ``augmented``)."""

    hf_gain: Optional[float]
    hf_gain_full: Optional[float]
    feedback_sign: Optional[float]
    zeros_reduced: np.ndarray
    zeros_full: np.ndarray
    aspr_reduced: Optional[bool]
    aspr_full: Optional[bool]
    reduced: Optional[AsprCheck]
    full: Optional[AsprCheck]
    full_error: Optional[str]


@dataclass(frozen=True)
class Thresholds:
    """The gain thresholds: k* of the reduced and of the full-order loop with F (the lower
    end of the stable interval that reaches the top of the scanned ``k_range``; None if
    there is none in range), the stable k intervals, and the stable k_P intervals of the PI
    loop with T_I = ``pi_ti`` in ``kp_range``."""

    k_star_reduced: Optional[float]
    k_star_full: Optional[float]
    k_intervals_reduced: np.ndarray
    k_intervals_full: np.ndarray
    pi_kp_stable: Optional[Tuple[float, float]]
    pi_kp_intervals: np.ndarray
    pi_ti: float
    kp_range: Tuple[float, float]
    k_range: Tuple[float, float]
    extra: Dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Bode:
    """Frequency responses of the full-order P and the reduced P_r at ``omega`` [rad/s]:
    magnitude [dB] and phase [deg]."""

    omega: np.ndarray
    full_mag_db: np.ndarray
    full_phase_deg: np.ndarray
    reduced_mag_db: np.ndarray
    reduced_phase_deg: np.ndarray


@dataclass(frozen=True)
class ControlModels:
    """python-control objects of an analysis (``Analysis.to_control()``): the full-order
    plant P (``StateSpace``), the reduced P_r and F(s) (``TransferFunction``), and the
    augmented plants P_r + F and P + F."""

    plant: Any
    reduced: Any
    pfc: Optional[Any]
    augmented_reduced: Optional[Any]
    augmented_full: Optional[Any]


def _known(d: Mapping[str, Any], names: Sequence[str]) -> Dict[str, Any]:
    return {k: v for k, v in d.items() if k not in names}


def _aspr_check(d: Optional[Mapping[str, Any]]) -> Optional[AsprCheck]:
    if d is None:
        return None
    names = ("aspr", "hf_gain", "minimum_phase", "relative_degree", "zeros")
    return AsprCheck(
        aspr=d["aspr"],
        hf_gain=d["hf_gain"],
        minimum_phase=d["minimum_phase"],
        relative_degree=d.get("relative_degree"),
        zeros=_complex(d.get("zeros")),
        extra=_known(d, names),
    )


@dataclass(frozen=True)
class Analysis:
    """The linear analysis of one scenario (``pfclab analyze``): poles and zeros of the
    linearized plant, the k_fr crossings of the sweep, the reduced model, the PFC F(s), the
    ASPR checks, the thresholds, the Bode data. ``to_dict()`` is the command's JSON object.
    """

    scenario: str
    n: int
    kfr: float
    kfr_source: str
    operating_speed: Optional[float]
    motor_damping: str
    relative_degree: int
    hf_gain: float
    poles: np.ndarray
    zeros: np.ndarray
    zero_crossing_kfr: Optional[float]
    real_pole_crossing_kfr: Optional[float]
    complex_pole_crossing_kfr: Optional[float]
    reduced: Reduced
    pfc: Optional[Pfc]
    design_error: Optional[str]
    augmented: Aspr
    thresholds: Thresholds
    bode: Bode
    friction: Dict[str, Any]
    paper: Dict[str, Any]
    timing_ms: Dict[str, Any]
    _json: Dict[str, Any] = field(repr=False, compare=False)
    _handle: "_native.AnalysisHandle" = field(repr=False, compare=False)

    @property
    def F(self) -> Tuple[np.ndarray, np.ndarray]:
        """F(s) as (numerator, denominator), highest power first."""
        if self.pfc is None:
            raise PfclabError(f"no PFC design: {self.design_error}")
        return self.pfc.num, self.pfc.den

    def plant_ss(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of the linearized plant in its velocity realization, shapes
        (2n+1, 2n+1), (2n+1, 1), (1, 2n+1), (1, 1): input the motor torque u [N m],
        output the motor speed [rad/s]. Its eigenvalues are ``poles``."""
        return self._handle.plant_ss()

    def to_control(self) -> ControlModels:
        """python-control objects (``pip install ./python[control]``)."""
        try:
            import control as ct
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Analysis.to_control() needs python-control: pip install './python[control]'") from e
        plant = ct.ss(*self.plant_ss())
        reduced = ct.tf(self.reduced.num, self.reduced.den)
        if self.pfc is None:
            return ControlModels(plant, reduced, None, None, None)
        pfc = ct.tf(self.pfc.num, self.pfc.den)
        return ControlModels(plant, reduced, pfc, ct.parallel(reduced, pfc), ct.parallel(plant, ct.ss(pfc)))

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of ``pfclab analyze --json`` (a copy)."""
        import copy

        return copy.deepcopy(self._json)

    def record(self, path: PathLike, open_at_end: bool = False) -> None:
        """Writes the analysis as a Rerun recording, as ``pfclab analyze --save`` does."""
        self._handle.record(_os.fspath(path), open_at_end)


def _analysis(d: Dict[str, Any], handle: "_native.AnalysisHandle") -> Analysis:
    red = d["reduced"]
    pfc_d = d["pfc"]
    if "error" in pfc_d:
        pfc, design_error = None, pfc_d["error"]
    else:
        names = ("num", "den", "gain", "poles", "zeros", "ld", "f0", "residual", "sylvester_cond")
        pfc = Pfc(
            num=_array(pfc_d["num"]),
            den=_array(pfc_d["den"]),
            gain=pfc_d["gain"],
            poles=_complex(pfc_d["poles"]),
            zeros=_complex(pfc_d["zeros"]),
            ld=_array(pfc_d.get("ld")),
            f0=pfc_d["f0"],
            residual=pfc_d["residual"],
            sylvester_cond=pfc_d["sylvester_cond"],
            extra=_known(pfc_d, names),
        )
        design_error = None
    au = d["augmented"]
    th = d["thresholds"]
    bo = d["bode"]
    tnames = (
        "k_star_reduced",
        "k_star_full",
        "k_intervals_reduced",
        "k_intervals_full",
        "pi_kp_stable",
        "pi_kp_intervals",
        "pi_ti",
        "kp_range",
        "k_range",
    )
    return Analysis(
        scenario=d["scenario"],
        n=d["n"],
        kfr=d["kfr"],
        kfr_source=d["kfr_source"],
        operating_speed=d["operating_speed"],
        motor_damping=d["motor_damping"],
        relative_degree=d["relative_degree"],
        hf_gain=d["hf_gain"],
        poles=_complex(d["poles"]),
        zeros=_complex(d["zeros"]),
        zero_crossing_kfr=d["zero_crossing_kfr"],
        real_pole_crossing_kfr=d["real_pole_crossing_kfr"],
        complex_pole_crossing_kfr=d["complex_pole_crossing_kfr"],
        reduced=Reduced(
            order=red["order"],
            num=_array(red["num"]),
            den=_array(red["den"]),
            poles=_complex(red["poles"]),
            zeros=_complex(red["zeros"]),
        ),
        pfc=pfc,
        design_error=design_error,
        augmented=Aspr(
            hf_gain=au["hf_gain"],
            hf_gain_full=au["hf_gain_full"],
            feedback_sign=au["feedback_sign"],
            zeros_reduced=_complex(au["zeros_reduced"]),
            zeros_full=_complex(au["zeros_full"]),
            aspr_reduced=au["aspr_reduced"],
            aspr_full=au["aspr_full"],
            reduced=_aspr_check(au["reduced"]),
            full=_aspr_check(au["full"]),
            full_error=au["full_error"],
        ),
        thresholds=Thresholds(
            k_star_reduced=th["k_star_reduced"],
            k_star_full=th["k_star_full"],
            k_intervals_reduced=_intervals(th["k_intervals_reduced"]),
            k_intervals_full=_intervals(th["k_intervals_full"]),
            pi_kp_stable=tuple(th["pi_kp_stable"]) if th["pi_kp_stable"] is not None else None,
            pi_kp_intervals=_intervals(th["pi_kp_intervals"]),
            pi_ti=th["pi_ti"],
            kp_range=tuple(th["kp_range"]),
            k_range=tuple(th["k_range"]),
            extra=_known(th, tnames),
        ),
        bode=Bode(
            omega=_array(bo["omega"]),
            full_mag_db=_array(bo["full_mag_db"]),
            full_phase_deg=_array(bo["full_phase_deg"]),
            reduced_mag_db=_array(bo["reduced_mag_db"]),
            reduced_phase_deg=_array(bo["reduced_phase_deg"]),
        ),
        friction=d["friction"],
        paper=d["paper"],
        timing_ms=d.get("timing_ms", {}),
        _json=d,
        _handle=handle,
    )


def analyze(
    scenario: Union[Scenario, str],
    n: Optional[int] = None,
    kfr: Optional[float] = None,
    speed: Optional[float] = None,
) -> Analysis:
    """The linear analysis of a scenario, as ``pfclab analyze --json`` computes it.

    Parameters
    ----------
    scenario : a Scenario, or a bundled name or TOML path
    n : number of grid intervals of the shaft (default: the scenario's ``plant.n``)
    kfr : linearize at this friction slope k_fr [N m s] (the design slope)
    speed : linearize at the slope of the friction curve (4) at this load speed [rad/s]
    """
    d, h = _native.analyze(_scenario(scenario), n=n, kfr=kfr, speed=speed)
    return _analysis(d, h)


# ---------------------------------------------------------------------------------------
# run


@dataclass(frozen=True)
class StepMetrics:
    """Measures of a speed after the measured step: time to 98 % of the reference and to
    stay within +-2 % [s] (None if never), overshoot [% of the step]."""

    t_rise: Optional[float]
    t_settle: Optional[float]
    overshoot_pct: float


@dataclass(frozen=True)
class Verdict:
    """What the run says about the loop: ``word`` (one of :data:`VERDICTS`), whether that
    is ``stable``, the sentence ``text``, and the evidence: the lambda-tracking summary,
    the full-order loop linearized at the end state, and the measured ripples."""

    word: str
    stable: bool
    text: str
    lambda_tracking: Optional[Dict[str, Any]]
    full_order: Optional[Dict[str, Any]]
    ripple: Optional[Dict[str, Any]]
    ripples: List[Dict[str, Any]]
    mode_ripple: Optional[Dict[str, Any]]

    def __str__(self) -> str:
        return self.word


@dataclass(frozen=True)
class Case:
    """One case of a run: the sampled signals on ``t`` [s] (attributes named as
    :data:`SIGNALS`), the field phi_dot(z, t) as ``field`` (shape (len(field_t),
    len(field_z)), z in m from the motor, times in s), the measures, ``k_final`` and the
    verdict. ``metrics`` and ``final`` are keyed by the JSON keys ``omega0``, ``omegaL``."""

    name: str
    t: np.ndarray
    r: np.ndarray
    y_r: np.ndarray
    omega_0: np.ndarray
    omega_L: np.ndarray
    ytilde: np.ndarray
    e: np.ndarray
    u: np.ndarray
    k: np.ndarray
    field: np.ndarray
    field_z: np.ndarray
    field_t: np.ndarray
    metrics: Dict[str, StepMetrics]
    final: Dict[str, Optional[float]]
    k_final: float
    t_adapted: Optional[float]
    verdict: Verdict
    divergence: Optional[Dict[str, Any]]
    oscillations: List[Dict[str, Any]]
    steps: int
    rhs_evals: int
    wall_ms: float

    @property
    def signals(self) -> Dict[str, np.ndarray]:
        """The sampled signals by name (:data:`SIGNALS`)."""
        return {s: getattr(self, s) for s in SIGNALS}


@dataclass(frozen=True)
class RunResult(Sequence[Case]):
    """The cases of one scenario's run (a sequence; also indexed by case name), and the
    totals. ``to_dict()`` is the JSON object of ``pfclab run --json``."""

    scenario: str
    cases: Tuple[Case, ...]
    steps: int
    rhs_evals: int
    wall_ms: float
    _json: Dict[str, Any] = field(repr=False, compare=False)
    _handle: "_native.RunHandle" = field(repr=False, compare=False)

    def __len__(self) -> int:
        return len(self.cases)

    def __iter__(self) -> Iterator[Case]:
        return iter(self.cases)

    def __getitem__(self, i: Union[int, str]) -> Case:  # type: ignore[override]
        if isinstance(i, str):
            for c in self.cases:
                if c.name == i:
                    return c
            raise KeyError(f"no case named {i!r} (cases: {', '.join(c.name for c in self.cases)})")
        return self.cases[i]

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of ``pfclab run --json`` (a copy)."""
        import copy

        return copy.deepcopy(self._json)

    def record(self, path: PathLike, open_at_end: bool = False) -> None:
        """Writes the run as a Rerun recording, as ``pfclab run --save`` does."""
        self._handle.record(_os.fspath(path), open_at_end)


def _case(d: Dict[str, Any], arrays: Dict[str, np.ndarray]) -> Case:
    for a in arrays.values():
        a.setflags(write=False)
    return Case(
        name=d["name"],
        t=arrays["t"],
        **{s: arrays[s] for s in SIGNALS},
        field=arrays["field"],
        field_z=arrays["field_z"],
        field_t=arrays["field_t"],
        metrics={k: StepMetrics(**v) for k, v in d["metrics"].items()},
        final=d["final"],
        k_final=d["k_final"],
        t_adapted=d["t_adapted"],
        verdict=Verdict(
            word=d["verdict"],
            stable=d["stable"],
            text=d["verdict_text"],
            lambda_tracking=d["lambda_tracking"],
            full_order=d["full_order"],
            ripple=d["ripple"],
            ripples=d["ripples"],
            mode_ripple=d["mode_ripple"],
        ),
        divergence=d["divergence"],
        oscillations=d["oscillations"],
        steps=d["steps"],
        rhs_evals=d["rhs_evals"],
        wall_ms=d["wall_ms"],
    )


def run(
    scenario: Union[Scenario, str],
    t_end: Optional[float] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    n: Optional[int] = None,
) -> RunResult:
    """The nonlinear closed loop of a scenario, every case, as ``pfclab run --json``.

    Parameters
    ----------
    scenario : a Scenario, or a bundled name or TOML path
    t_end : end time [s] (default: the scenario's ``sim.t_end``)
    rtol : relative tolerance of the integration
    atol : absolute tolerance [rad/s]
    n : number of grid intervals of the shaft
    """
    d, arrays, h = _native.run(_scenario(scenario), t_end=t_end, rtol=rtol, atol=atol, n=n)
    cases = tuple(_case(c, a) for c, a in zip(d["cases"], arrays))
    return RunResult(
        scenario=d["scenario"],
        cases=cases,
        steps=d["steps"],
        rhs_evals=d["rhs_evals"],
        wall_ms=d["wall_ms"],
        _json=d,
        _handle=h,
    )


# ---------------------------------------------------------------------------------------
# atlas


def _column(values: List[str]) -> np.ndarray:
    """A CSV column as numpy: bool for true/false, int or float (NaN where empty) for
    numbers, str otherwise."""
    present = [v for v in values if v != ""]
    if present and all(v in ("true", "false") for v in present):
        if len(present) == len(values):
            return np.array([v == "true" for v in values], dtype=bool)
        return np.array([None if v == "" else v == "true" for v in values], dtype=object)
    try:
        if len(present) == len(values):
            return np.array([int(v) for v in values], dtype=np.int64)
    except ValueError:
        pass
    try:
        return np.array([float(v) if v != "" else np.nan for v in values], dtype=float)
    except ValueError:
        return np.array(values, dtype=str)


@dataclass(frozen=True)
class Atlas(Mapping[str, np.ndarray]):
    """A robustness study: one row per design and point, as the command's CSV
    (``pfclab atlas --csv``). It is a mapping of column names to numpy arrays (also
    ``columns``; ``verdict`` holds :data:`VERDICTS` words or ``not-simulated``); ``jsonl`` is
    the file ``--out`` writes, ``summary`` the text the command prints, ``rows`` the number
    of rows."""

    columns: Dict[str, np.ndarray]
    jsonl: str
    summary: str

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    def __len__(self) -> int:
        return len(self.columns)

    @property
    def rows(self) -> int:
        """The number of rows (designs × points)."""
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def to_pandas(self) -> Any:
        """The columns as a pandas DataFrame (``pip install pandas``)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Atlas.to_pandas() needs pandas: pip install pandas") from e
        return pd.DataFrame(self.columns)


def atlas(
    scenario: Union[Scenario, str],
    grid: Optional[Mapping[str, Tuple[float, float, int]]] = None,
    sample: Optional[str] = None,
    params: Optional[Mapping[str, Tuple[float, float]]] = None,
    seed: int = 0,
    jobs: Optional[int] = None,
) -> Atlas:
    """A robustness study of a scenario's design over plant (or design) parameters, as
    ``pfclab atlas`` computes it.

    Parameters
    ----------
    scenario : a Scenario, or a bundled name or TOML path
    grid : a full grid, ``{name: (from, to, count)}`` with factors on the scenario's value,
        e.g. ``{"tau_st": (0.5, 1.5, 41), "J2": (0.5, 1.5, 41)}`` (1 to 6 axes)
    sample : instead of a grid, ``"sobol:N"`` or ``"lhs:N"`` points over ``params``
    params : the ranges of a sampled design, ``{name: (from, to)}`` (factors)
    seed : seed of the sampled design (the same seed gives the same points)
    jobs : worker threads (default: one per core); the results do not depend on it
    """
    g = [(k, float(v[0]), float(v[1]), int(v[2])) for k, v in grid.items()] if grid is not None else None
    p = [(k, float(v[0]), float(v[1])) for k, v in params.items()] if params is not None else None
    text, jsonl, summary = _native.atlas(_scenario(scenario), grid=g, sample=sample, params=p, seed=seed, jobs=jobs)
    rows = list(_csv.reader(_io.StringIO(text)))
    header, body = rows[0], rows[1:]
    columns = {h: _column([r[i] for r in body]) for i, h in enumerate(header)}
    return Atlas(columns=columns, jsonl=jsonl, summary=summary)


# ---------------------------------------------------------------------------------------
# record


def has_rerun() -> bool:
    """Whether this build writes Rerun recordings (``record``)."""
    return _native.has_rerun()


def record(result: Union[Analysis, RunResult], path: PathLike, open_at_end: bool = False) -> None:
    """Writes an analysis or a run as a Rerun recording (.rrd), the same file as
    ``pfclab analyze --save PATH`` or ``pfclab run --save PATH``. The file appears
    complete under ``path`` or not at all. ``open_at_end``: the viewer opens at the last
    time (a picture of the end state), as ``--open-at-end``."""
    if not isinstance(result, (Analysis, RunResult)):
        raise TypeError(f"record takes the result of pfclab.analyze or pfclab.run, not {type(result).__name__}")
    result.record(path, open_at_end)
