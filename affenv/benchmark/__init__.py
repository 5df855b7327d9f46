"""The benchmark: a frozen protocol, one scorer, statistics that decide, a scorecard.

- :mod:`affenv.benchmark.protocol`: :data:`~affenv.benchmark.protocol.V1` (tasks, presets,
  seeds, the episode cost) and the typed per-episode record;
- :mod:`affenv.benchmark.methods`: the method interface (SB3's ``predict``), the registry
  (filled by the ``affenv.methods`` entry points of ``baselines`` and ``agents``) and
  ``module:attr`` / ``file.py:attr`` user methods;
- :mod:`affenv.benchmark.scoring`: one episode runner for every method, as jobs of
  :mod:`affenv.util.execution`, and ``scores.json``;
- :mod:`affenv.benchmark.scorecard`: geometric-mean cost ratios, win rates, probability of
  improvement and the headline score (rliable's statistics, from :mod:`affenv.util.statistics`),
  the scorecard and its figures;
- :mod:`affenv.benchmark.cli`: ``affenv-eval --protocol v1``.

Nothing here imports a controller or an agent: methods reach the scorer only through the
registry. matplotlib is imported only by the figures.
"""

from affenv.benchmark.methods import Method, register, resolve
from affenv.benchmark.protocol import PROTOCOLS, V1, EpisodeRecord, Protocol, episode_cost

__all__ = ["PROTOCOLS", "V1", "EpisodeRecord", "Method", "Protocol", "episode_cost", "register",
           "resolve"]
