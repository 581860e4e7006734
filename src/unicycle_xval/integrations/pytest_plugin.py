"""The pytest plugin of unicycle-xval (entry point ``pytest11``: ``unicycle_xval``): check your own model with the
suite's conformance matrix, or write your own checks on the same comparisons.

Options (group ``unicycle-xval``)::

    --xval-mjcf FILE            your MJCF for the MuJoCo simulators, simulated as written
    --xval-urdf FILE            your URDF for the PyBullet simulators, simulated as written
                                (one such option per format of unicycle_xval.core.formats)
    --xval-params FILE.toml     parameters over Table 1 / Table 3 (the reference's, and the suite's own models')
    --xval-simulator NAME       a simulator to run (repeatable; default: those that take the files given, or all)
    --xval-scenario NAME        a scenario to run (repeatable; default: all)
    --xval-duration SECONDS     run every scenario this long instead of its own 5 s
    --xval-reference NAME       the reference simulator (default: lagrange)
    --xval-reference-from-model take the reference's plant parameters from the model file's card
    --xval-tolerances FILE.toml a tolerance file instead of the packaged one

They mean what the same flags of ``unicycle-xval compare`` mean and are checked by the same code
(:func:`unicycle_xval.integrations.conformance.configure`); bad input is a pytest usage error naming the option.

Fixtures (session scope): ``xval_config``, the checked :class:`~unicycle_xval.integrations.conformance.Config`;
``xval_compare``, its :class:`~unicycle_xval.integrations.conformance.Matrix`: ``xval_compare.result(sim, scenario)``,
``xval_compare.check(sim, scenario)``, ``xval_compare(scenario)``, each comparison computed once per scenario in a
session. A test that takes the arguments ``xval_simulator`` and ``xval_scenario`` (or one of them) is
parametrized over the selected pairs, with the ids ``<simulator>-<scenario>``: that is how
``pytest --pyargs unicycle_xval.integrations.conformance`` makes ``test_agrees[<simulator>-<scenario>]``.

:func:`require` imports a test dependency: a skip with a reason where it is missing, a failure under CI.
"""

from __future__ import annotations

import importlib
import os
import re
from types import ModuleType

import pytest

from ..core.formats import FORMATS

_FLAGS = (*FORMATS, "params", "simulator", "scenario", "duration", "reference", "reference-from-model",
          "tolerances")
_CONFIG = pytest.StashKey["object"]()
_MATRIX = pytest.StashKey["object"]()


def require(module: str, reason: str | None = None) -> ModuleType:
    """``module``, imported. Missing: a skip with ``reason`` (or one naming the module), except where the
    environment variable ``CI`` is set, where a declared test dependency must be there, so the test fails. Called
    in a test or at a test module's top (then the whole module skips)."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        why = reason or f"{module} is not installed"
        if os.environ.get("CI"):
            pytest.fail(f"{why} ({type(exc).__name__}: {exc}); under CI (CI is set) a test dependency must be "
                        "installed: pip install -e '.[test]'", pytrace=False)
        pytest.skip(f"{why} ({exc})", allow_module_level=True)


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("unicycle-xval", "unicycle-xval conformance (pytest --pyargs unicycle_xval.integrations.conformance)")
    for flag, fmt in FORMATS.items():
        group.addoption(f"--xval-{flag}", metavar="FILE", default=None,
                        help=f"your {fmt.name} model for the {fmt.engine} simulators, simulated exactly as written")
    group.addoption("--xval-params", metavar="FILE.toml", default=None,
                    help="parameter file over Table 1 / Table 3 (the reference runs with it)")
    group.addoption("--xval-simulator", metavar="NAME", action="append", default=None,
                    help="simulator to check (repeatable; default: the ones that take the model files given, "
                         "else every registered one)")
    group.addoption("--xval-scenario", metavar="NAME", action="append", default=None,
                    help="scenario to run (repeatable; default: all)")
    group.addoption("--xval-duration", metavar="SECONDS", type=float, default=None,
                    help="run every scenario this long instead of its own 5 s (a quick check)")
    group.addoption("--xval-reference", metavar="NAME", default="lagrange",
                    help="reference simulator (default: lagrange)")
    group.addoption("--xval-reference-from-model", action="store_true", default=False,
                    help="take the reference's plant parameters from the model file (its model card)")
    group.addoption("--xval-tolerances", metavar="FILE.toml", default=None,
                    help="tolerance file (default: the packaged one)")


def _given(config: pytest.Config) -> bool:
    """Whether any --xval option was given (else the plugin stays idle until a test asks for it)."""
    return any(config.getoption(f"xval_{flag.replace('-', '_')}") not in (None, False, "lagrange")
               for flag in _FLAGS)


def _usage_error(message: str) -> pytest.UsageError:
    """The command line's message with its flags named as this plugin's (``--mjcf`` -> ``--xval-mjcf``)."""
    flags = "|".join(sorted(map(re.escape, _FLAGS), key=len, reverse=True))
    return pytest.UsageError(re.sub(rf"(?<![\w-])--({flags})(?![\w-])", r"--xval-\1", message))


def xval_config_of(config: pytest.Config):
    """The session's :class:`~unicycle_xval.integrations.conformance.Config` from the ``--xval-*`` options (built once)."""
    if _CONFIG not in config.stash:
        from .conformance import ConfigError, configure

        opt = config.getoption
        try:
            config.stash[_CONFIG] = configure(
                model_files={flag: opt(f"xval_{flag}") for flag in FORMATS}, params=opt("xval_params"),
                simulators=opt("xval_simulator"), scenarios=opt("xval_scenario"), duration=opt("xval_duration"),
                reference=opt("xval_reference"), tolerances=opt("xval_tolerances"),
                reference_from_model=opt("xval_reference_from_model"))
        except ConfigError as exc:
            raise _usage_error(str(exc)) from None
    return config.stash[_CONFIG]


def xval_matrix_of(config: pytest.Config):
    """The session's :class:`~unicycle_xval.integrations.conformance.Matrix` (its comparisons cached for the session)."""
    if _MATRIX not in config.stash:
        from .conformance import Matrix

        config.stash[_MATRIX] = Matrix(xval_config_of(config))
    return config.stash[_MATRIX]


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "conformance: the unicycle-xval simulators x scenarios verdict matrix")
    if _given(config):  # bad input is a usage error before anything runs
        xval_config_of(config)


def pytest_report_header(config: pytest.Config) -> str | None:
    if _CONFIG in config.stash:
        return f"unicycle-xval conformance: {config.stash[_CONFIG].describe()}"
    return None


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    names = [n for n in ("xval_simulator", "xval_scenario") if n in metafunc.fixturenames]
    if not names:
        return
    cfg = xval_config_of(metafunc.config)
    if len(names) == 2:
        pairs = cfg.pairs
        metafunc.parametrize(("xval_simulator", "xval_scenario"), pairs,
                             ids=[cfg.pair_id(sim, sc) for sim, sc in pairs])
    elif names == ["xval_simulator"]:
        metafunc.parametrize("xval_simulator", list(cfg.simulators), ids=list(cfg.simulators))
    else:
        scenarios = [sc.name for sc in cfg.scenarios]
        metafunc.parametrize("xval_scenario", scenarios, ids=scenarios)


@pytest.fixture(scope="session")
def xval_config(request: pytest.FixtureRequest):
    """The checked conformance configuration of this session (the ``--xval-*`` options)."""
    return xval_config_of(request.config)


@pytest.fixture(scope="session")
def xval_compare(request: pytest.FixtureRequest):
    """The session's :class:`~unicycle_xval.integrations.conformance.Matrix`: ``xval_compare.result(simulator, scenario)``,
    ``.check(simulator, scenario)``, ``xval_compare(scenario)`` (a Comparison); each scenario compared once."""
    return xval_matrix_of(request.config)
