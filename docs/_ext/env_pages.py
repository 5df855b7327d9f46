"""One page per registered environment, generated from the registry at every build.

For each ID of :data:`affenv.ENV_IDS`, ``docs/environments/<name>.md``: the ID and its
``gym.make`` call, the class docstring (its tables of observation, action, reward, start
and episode end), the action and observation spaces of a made instance, its keyword
arguments (name, default as the made instance resolves it, meaning from the ``Args``
sections of the class and its bases) and an animation made from the environment's own
``rgb_array`` frames. Gymnasium generates its environment pages the same way; written here
because its generator is tied to its own repository layout.
"""

from __future__ import annotations

import inspect
import re
import textwrap
from pathlib import Path
from typing import Any

#: simulated seconds of each animation, and frames per second of the GIF
CLIP_SECONDS = 3.0
CLIP_FPS = 20
_ROLE = re.compile(r":(?:py:)?(class|func|meth|mod|data|attr|obj):`~?([^`]+)`")


def _markdown(text: str) -> str:
    """A docstring as MyST: dedented, RST roles as MyST roles, ``code`` as `code`."""
    text = textwrap.dedent(text).strip("\n")
    text = _ROLE.sub(lambda m: f"`{m.group(2)}`", text)
    return re.sub(r"``([^`]+)``", r"`\1`", text)


def _class_docstring(cls: type) -> str:
    """The class's docstring, and its base's if it has no sections of its own (a task
    variant of the residual env says only which task)."""
    parts = []
    for klass in cls.__mro__:
        doc = klass.__doc__ or ""
        first, _, rest = doc.partition("\n")
        parts.append(first.strip() + "\n\n" + textwrap.dedent(rest))
        if "## " in doc or "Args:" in doc:
            break
    text = "\n\n".join(parts)
    return text.split("Args:", 1)[0]  # the arguments are the table below


def _args_sections(cls: type) -> dict[str, str]:
    """``{name: meaning}`` from the Google-style ``Args:`` sections of ``cls`` and its
    bases (the class's own first)."""
    out: dict[str, str] = {}
    for klass in cls.__mro__:
        doc = inspect.getdoc(klass) or ""
        if "Args:" not in doc:
            continue
        body = doc.split("Args:", 1)[1]
        current: list[str] | None = None
        names: list[str] = []
        for line in body.splitlines():
            if line and not line.startswith(" "):
                break  # the section ends at the next unindented line
            match = re.match(r"^    (\w[\w, ]*):\s*(.*)$", line)
            if match:
                if current is not None:
                    for name in names:
                        out.setdefault(name, " ".join(current))
                names = [n.strip() for n in match.group(1).split(",")]
                current = [match.group(2).strip()]
            elif current is not None and line.strip():
                current.append(line.strip())
        if current is not None:
            for name in names:
                out.setdefault(name, " ".join(current))
    return out


def _keyword_arguments(cls: type) -> list[str]:
    names: list[str] = []
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        for p in inspect.signature(init).parameters.values():
            if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD) and p.name != "self" \
                    and p.name not in names:
                names.append(p.name)
    return names


def _default(cls: type, name: str) -> Any:
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        parameter = None if init is None else inspect.signature(init).parameters.get(name)
        if parameter is not None and parameter.default is not inspect.Parameter.empty:
            return parameter.default
    return inspect.Parameter.empty


def _cell(text: str) -> str:
    return _markdown(text).replace("|", "\\|").replace("\n", " ")


def _animation(env_id: str, path: Path) -> None:
    """A GIF of ``CLIP_SECONDS`` of the environment from its own ``rgb_array`` frames: the
    paper's AFFTCFIC acting on the task environments, the zero correction (the base alone)
    on the residual ones."""
    import gymnasium as gym
    import numpy as np
    from PIL import Image

    env = gym.make(env_id, render_mode="rgb_array")
    unwrapped = env.unwrapped
    dt = float(getattr(unwrapped, "dt", None) or unwrapped.agent_dt)
    policy = None
    if not hasattr(unwrapped, "agent_dt"):
        from baselines import AFFTCFIC

        policy = AFFTCFIC.from_env(env)
    obs, _ = env.reset(seed=0)
    every = max(1, round(1.0 / (CLIP_FPS * dt)))
    frames = []
    for step in range(round(CLIP_SECONDS / dt)):
        action = (policy.predict(obs, deterministic=True)[0] if policy is not None
                  else np.zeros(env.action_space.shape, dtype=np.float32))
        obs, _, terminated, truncated, _ = env.step(action)
        if step % every == 0:
            frames.append(Image.fromarray(env.render()).convert("P", palette=Image.ADAPTIVE))
        if terminated or truncated:
            break
    env.close()
    frames[0].save(path, save_all=True, append_images=frames[1:], loop=0,
                   duration=round(1000 / CLIP_FPS), optimize=True)


def environment_page(env_id: str, folder: Path) -> str:
    """The Markdown of ``env_id``'s page (and its animation, written into ``folder``)."""
    import gymnasium as gym

    spec = gym.spec(env_id)
    env = gym.make(env_id)
    cls = type(env.unwrapped)
    made = {name: getattr(env.unwrapped, name) for name in _keyword_arguments(cls)
            if isinstance(getattr(env.unwrapped, name, None), (int, float, str, bool))}
    action_space, observation_space = env.action_space, env.observation_space
    env.close()
    slug = env_id.split("/")[-1]
    _animation(env_id, folder / f"{slug}.gif")
    meanings = _args_sections(cls)
    rows = []
    for name in _keyword_arguments(cls):
        default = made.get(name, _default(cls, name))
        shown = "(required)" if default is inspect.Parameter.empty else f"`{default!r}`"
        rows.append(f"| `{name}` | {shown} | {_cell(meanings.get(name, ''))} |")
    return "\n".join([
        f"# {env_id}", "",
        f"![{env_id}: {CLIP_SECONDS:g} s from its own rgb_array frames]({slug}.gif)", "",
        "```python",
        "import gymnasium as gym",
        "import affenv  # registers the IDs",
        "",
        f'env = gym.make("{env_id}")',
        "```", "",
        f"Entry point `{spec.entry_point}`; max episode steps: "
        f"{spec.max_episode_steps or 'set by the environment (duration)'}.", "",
        "| | |", "|---|---|",
        f"| Action space | `{action_space}` |",
        f"| Observation space | `{observation_space}` |", "",
        "## Description", "",
        _markdown(_class_docstring(cls)).replace("\n# ", "\n### ").replace("\n## ", "\n### "),
        "", "## Keyword arguments", "",
        "Defaults as `gym.make` resolves them; the meanings are the class's `Args`.", "",
        "| kwarg | default | meaning |", "|---|---|---|", *rows, "",
        f"The animation: {CLIP_SECONDS:g} s of the seed-0 episode, every "
        f"{round(1000 / CLIP_FPS)} ms of simulated time a frame "
        "(`docs/_ext/env_pages.py`).", ""])


def write_pages(app: Any) -> None:
    import affenv

    folder = Path(app.srcdir) / "environments"
    folder.mkdir(exist_ok=True)
    names = []
    for env_id in affenv.ENV_IDS:
        slug = env_id.split("/")[-1]
        (folder / f"{slug}.md").write_text(environment_page(env_id, folder))
        names.append(slug)
    (folder / "index.md").write_text("\n".join([
        "# Environments", "",
        "Every registered ID (`affenv.ENV_IDS`), its page generated from the registry at "
        "build time.", "",
        "```{toctree}", ":maxdepth: 1", "", *names, "```", ""]))


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", write_pages)
    return {"parallel_read_safe": True, "version": "1"}
