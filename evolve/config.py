"""Training configuration: one dataclass, named presets, TOML files, and their validation."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

from evolve.cppn import CPPNConfig
from evolve.ensemble import Architecture
from evolve.ga import GAConfig
from evolve.lamarck import LamarckConfig
from evolve.policy import PolicyConfig
from mjthread.files import regular_file
from evolve.presets import ConfigError
from mjthread import validate
from mjthread.backends import BACKENDS, check_options
from mjthread.geometry import MAX_DISTANCE
from mjthread.shapes import GOAL_SHAPES, check_shapes
from mjthread.tasks import GOALS


LIMITS = {"moves": (1, 100), "generations": (1, 10**7), "population": (2, 100_000), "tasks": (0, 10**6),
          "resolution": (8, 1024), "eval_tasks": (1, 10**6), "select_tasks": (0, 10**6), "islands": (1, 100_000),
          "migration_every": (0, 10**7), "kernel_size": (1, 255), "seed": (0, 2**63 - 1), "actions": (0, 1000)}
"""Allowed range of each integer setting (beyond them a run would not fit any machine)."""


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Everything that determines a training run (with its seed, the whole run)."""

    # What a run is: the task, the budget, the seed (what most runs set)
    backend: str = "mujoco"
    """Thread simulator: one of mjthread.BACKENDS (the physics-grounded variant by default)."""
    backend_options: dict = dataclasses.field(default_factory=dict)
    """Keyword options for the backend (e.g. n_nodes, max_angle)."""
    moves: int = 1
    """Moves per task (N): 1 = one-step, 2 = two-step."""
    actions: int = 0
    """Actions per episode, K: the policy observes and acts again up to K times, or stops (0: K = moves, the paper's)."""
    goals: str = "moves"
    """Goals of the tasks: "moves" (N random moves from the start), "random" or "shapes" (order-free; see mjthread.make_tasks)."""
    shapes: tuple = GOAL_SHAPES
    """With goals "shapes": the named shapes (`mjthread.shapes.SHAPES`) the goals are drawn from, uniformly, in this order."""
    generations: int = 200
    """Generations to evolve."""
    population: int = 64
    """Individuals per generation."""
    tasks: int = 0
    """Fresh training tasks per generation (every individual plays them); 0 means the paper's 64 (one-step) or 32 (more moves)."""
    seed: int = 0
    """Seed of every random draw of the run."""
    policy: dict = dataclasses.field(default_factory=dict)
    """Overrides of evolve.policy.PolicyConfig fields (inputs, activation, pick_on_thread, place_on_goal)."""
    init_from: str = ""
    """Run folder whose last population starts this run instead of random CPPNs, e.g. a kinematic run before a physics one (same population and network; empty: random, the paper's)."""
    eval_tasks: int = 512
    """Fresh tasks of the final evaluation of the best individual."""
    device: str = "cpu"
    """Torch device for the CNN ("cpu", "cuda")."""

    # The network and the GA (the paper's values by default)
    resolution: int = 48
    """Cells per side of the CNN's input and output maps."""
    layers: tuple = Architecture().layers
    """CNN layers as (in, out) maps per convolution."""
    kernel_size: int = Architecture().kernel_size
    """Kernel side at resolution 48."""
    threshold: float = 0.1
    """Viability threshold on D(start, goal)."""
    elite: float = GAConfig().elite
    """Fraction of the population kept as parents."""
    mutation_rate: float = GAConfig().mutation_rate
    """Probability that a child's CPPN mutates."""
    modify_share: float = GAConfig().modify_share
    """Share of mutations that modify a CPPN."""
    replace_share: float = GAConfig().replace_share
    """Share of mutations that replace a CPPN (the rest copy another slot)."""
    cppn: dict = dataclasses.field(default_factory=dict)
    """Overrides of evolve.cppn.CPPNConfig fields (grow, max_depth, ...)."""
    fitness: str = "final"
    """What selection minimises: "final" (the score at the episode's end) or "per_action" (the mean over its actions)."""

    # Search options beyond the paper's GA (docs/policy.md), off by default; each one's study is in docs/results.md
    distinct_elite: bool = GAConfig().distinct_elite
    """Keep only distinct ensembles in the elite (off: clones may fill it, as in the paper)."""
    islands: int = GAConfig().islands
    """Sub-populations bred apart (docs/policy.md); 1: one population, the paper's."""
    migration_every: int = 0
    """With islands: every this many generations each island's best joins the next island in a ring (0: never)."""
    elite_memory: bool = False
    """Rank a surviving elite by its mean score over every generation it was evaluated in (off: this generation's only, the paper's)."""
    fitness_clip: float = 0.0
    """Selection sees each task score clipped at this value (0: unclipped, the paper's); logs and evaluations do not."""
    lamarck: dict = dataclasses.field(default_factory=dict)
    """Overrides of evolve.lamarck.LamarckConfig fields (steps, individuals, ...): Lamarckian tuning from labelled moves; off by default."""
    select_tasks: int = 0
    """Held-out tasks on which the distinct champions of the run's second half are scored to choose the final policy (0: the last generation's best, the paper's)."""

    def __post_init__(self):
        try:
            validate.choice(self.backend, "backend", sorted(BACKENDS))
            for name, (low, high) in LIMITS.items():  # numpy integers are welcome, and stored as ints
                object.__setattr__(self, name, validate.integer(getattr(self, name), name, low, high))
            for name, high in (("threshold", MAX_DISTANCE), ("fitness_clip", 1e9)):
                value = validate.number(getattr(self, name), name, 0.0, high, open_high=name == "threshold")
                if not isinstance(getattr(self, name), (int, float)):  # a numpy number, stored as a float
                    object.__setattr__(self, name, value)
            validate.boolean(self.elite_memory, "elite_memory")
            validate.choice(self.goals, "goals", GOALS)
            object.__setattr__(self, "shapes", check_shapes(self.shapes))
            validate.choice(self.fitness, "fitness", ("final", "per_action"))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        if self.goals != "moves" and not self.actions:
            raise ConfigError(f"goals {self.goals!r} are not made by moves: set actions (the episode's length) >= 1")
        if self.shapes != GOAL_SHAPES and self.goals != "shapes":
            raise ConfigError(f"shapes {','.join(self.shapes)}: the tasks' goals are {self.goals}, not shapes; set goals = \"shapes\"")
        if self.migration_every and self.islands == 1:
            raise ConfigError(f"migration_every {self.migration_every} needs islands > 1 (one population has nowhere to migrate to)")
        if self.elite_memory and self.islands > 1:
            raise ConfigError("elite_memory ranks one population's elite and does not combine with islands; drop one of them")
        for name in ("backend_options", "cppn", "policy", "lamarck"):
            if not isinstance(getattr(self, name), dict):
                raise ConfigError(f"{name} must be a table of settings, got {getattr(self, name)!r}")
        if not isinstance(self.init_from, str):
            raise ConfigError(f"init_from must be a run folder (a string; empty: random CPPNs), got {self.init_from!r}")
        if not isinstance(self.device, str) or not self.device:
            raise ConfigError(f"device must be a torch device name such as 'cpu' or 'cuda', got {self.device!r}")
        for prefix, build in (("", lambda: object.__setattr__(self, "layers", self.architecture.layers)), ("", lambda: self.ga),
                              ("backend_options: ", lambda: check_options(self.backend, self.backend_options)), ("cppn: ", lambda: self.cppn_config),
                              ("policy: ", lambda: self.policy_config), ("lamarck: ", lambda: self.lamarck_config)):
            try:
                build()
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"{prefix}{exc}") from None
        if self.layers[0][0] != len(self.policy_config.inputs):
            raise ConfigError(f"layers: the first layer takes {self.layers[0][0]} maps but the policy has "
                              f"{len(self.policy_config.inputs)} inputs ({', '.join(self.policy_config.inputs)})")
        if self.policy_config.checks and self.lamarck_config.steps:
            raise ConfigError("lamarck.steps: Lamarckian tuning learns the CNN's pick and place cells, which the traced "
                              "policy (policy.checks) does not play; drop one of them")
        if "pick" in self.policy_config.inputs:
            if len(self.layers) != 1:
                raise ConfigError(f"policy.inputs: the pick map needs a one-layer CNN, but layers has {len(self.layers)}")
            if self.lamarck_config.steps:
                raise ConfigError("policy.inputs: Lamarckian tuning does not train the pick map's kernels; drop one of them")

    @property
    def tasks_per_generation(self) -> int:
        """`tasks`, or the paper's default for the number of moves."""
        return self.tasks or (64 if self.moves == 1 else 32)

    @property
    def architecture(self) -> Architecture:
        return Architecture(self.layers, self.kernel_size)

    @property
    def ga(self) -> GAConfig:
        return GAConfig(self.population, self.elite, self.mutation_rate, self.modify_share, self.replace_share,
                        self.distinct_elite, self.islands)

    @property
    def cppn_config(self) -> CPPNConfig:
        return CPPNConfig(**self.cppn)

    @property
    def policy_config(self) -> PolicyConfig:
        return PolicyConfig(**self.policy)

    @property
    def lamarck_config(self) -> LamarckConfig:
        return LamarckConfig(**self.lamarck)

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["layers"] = [list(layer) for layer in self.layers]
        data["shapes"] = list(self.shapes)
        return data

    @classmethod
    def from_dict(cls, data: dict, where: str = "config") -> "TrainConfig":
        """Build from plain values; unknown keys raise ConfigError naming `where` and the key."""
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: expected a table of settings")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"{where}: unknown setting {unknown[0]!r}; valid: {', '.join(sorted(known))}")
        try:
            return cls(**data)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
        except TypeError as exc:
            raise ConfigError(f"{where}: {exc}") from None


def assign(settings: dict, assignment: str, flag: str = "--set") -> None:
    """Apply one `KEY=VALUE` (of `flag`, for the error line): a TOML value (a bare word is a
    string), dotted keys into tables."""
    key, sep, text = assignment.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"{flag} {assignment!r}: expected KEY=VALUE (a TOML value)")
    try:
        value = tomllib.loads(f"value = {text.strip()}")["value"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    set_dotted(settings, key.strip(), value)


def set_dotted(settings: dict, key: str, value) -> None:
    """settings[a][b][c] = value for the key "a.b.c", making (copies of) the tables on the way;
    a table in the way that is not one is replaced."""
    *tables, last = key.split(".")
    target = settings
    for name in tables:
        target[name] = dict(target.get(name) or {}) if isinstance(target.get(name, {}), dict) else {}
        target = target[name]
    target[last] = value


def load_toml(path: str | Path) -> dict:
    """Settings from a TOML file (flat keys as in TrainConfig; [backend_options], [cppn] and
    [policy] tables), or from a JSON file such as a run's own config.json."""
    path = Path(path)
    if path.suffix.lower() not in (".toml", ".json"):
        raise ConfigError(f"config file {path}: expected a .toml file (or a run's config.json)")
    try:
        with open(regular_file(path, "config file ", ConfigError), "rb") as f:
            if path.suffix.lower() == ".json":
                data = json.load(f)
            else:
                data = tomllib.load(f)
    except OSError as exc:
        raise ConfigError(f"config file {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {path}: not valid TOML: {exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {path}: not valid JSON: {exc}") from None
    except RecursionError:
        raise ConfigError(f"config file {path}: nested too deeply to be read") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path}: expected a table of settings")
    return data
