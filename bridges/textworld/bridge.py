"""TextWorld as an infoseeker bridge: games made by TextWorld's own generator (its coin-collector
and treasure-hunter challenges, two difficulties each), seeded so that instance N is always the
same game, compiled once into a cache. Protocol: docs/bridge.md.

    python bridge.py            serve the protocol on stdin/stdout
    python bridge.py --solve    play every instance's walkthrough; print the figures
"""

import json
import os
import re
import sys
import tempfile

import textworld
from textworld.challenges import CHALLENGES
from textworld.generator.game import GameOptions

INSTANCES = 50

# name -> (challenge, settings, seed base)
TASKS = {
    "coin": ("tw-coin_collector", {"level": 5}, 10_000),
    "coin-hard": ("tw-coin_collector", {"level": 15}, 20_000),
    "treasure": ("tw-treasure_hunter", {"level": 5}, 30_000),
    "treasure-hard": ("tw-treasure_hunter", {"level": 15}, 40_000),
}

DOMAIN = (
    "You play a text adventure: rooms joined by exits, objects and containers in them. Type "
    "one command per turn, such as 'go north', 'look', 'inventory', 'examine X', 'take X', "
    "'open X', 'put X on Y', 'insert X into Y' or 'unlock X with Y'. The game answers in words."
)

INFOS = textworld.EnvInfos(description=True, inventory=True, admissible_commands=True,
                           policy_commands=True, objective=True, won=True, lost=True)


def cache_dir():
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "infoseeker", "textworld")


def game_file(task, instance):
    """The compiled game of the instance, generated and cached on first use."""
    path = os.path.join(cache_dir(), f"{task}-{instance}.z8")
    if os.path.exists(path) and os.path.exists(path[:-3] + ".json"):
        return path
    challenge, settings, base = TASKS[task]
    os.makedirs(cache_dir(), exist_ok=True)
    with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
        opts = GameOptions()
        opts.seeds = base + instance
        opts.path = os.path.join(tmp, "game.z8")
        game = CHALLENGES[challenge][1](dict(settings), opts)
        built = textworld.generator.compile_game(game, opts)
        # Moved into place whole: a concurrent bridge sees the old state or the new, never half.
        os.replace(built[:-3] + ".json", path[:-3] + ".json")
        os.replace(built, path)
    return path


def tidy(text):
    """The game's words without its command prompt and status line, blank runs collapsed."""
    text = (text or "").split("\n>")[0]
    return re.sub(r"\n\s*\n+", "\n\n", text).strip()


def view_of(state):
    return tidy(state["description"]) + "\n\n" + tidy(state["inventory"])


class Episode:
    def __init__(self, task, instance):
        self.env = textworld.start(game_file(task, instance), request_infos=INFOS)
        self.state = self.env.reset()

    def step(self, command):
        command = command.strip()
        admissible = self.state["admissible_commands"] or []
        self.state, _, done = self.env.step(command)
        won = bool(self.state["won"])
        text = tidy(self.state.feedback)
        ok = command in admissible or not text.startswith(("You can't", "That's not"))
        return {"observation": text, "ok": ok, "goal_reached": won, "done": bool(done),
                "actions": sorted(self.state["admissible_commands"] or []),
                "view": view_of(self.state)}


def reset_answer(ep):
    s = ep.state
    return {
        "domain": DOMAIN,
        "goal": tidy(s["objective"]),
        "observation": tidy(s["description"]),
        "actions": sorted(s["admissible_commands"] or []),
        "view": view_of(s),
        "truth": "walkthrough: " + "; ".join(s["policy_commands"] or []),
    }


def serve():
    # The protocol owns stdout; anything the libraries print goes to stderr, the bridge's log.
    out = sys.stdout
    sys.stdout = sys.stderr

    def send(obj):
        out.write(json.dumps(obj) + "\n")
        out.flush()

    episode = None
    for line in sys.stdin:
        try:
            req = json.loads(line)
            op = req.get("op")
            if op == "hello":
                send({"protocol": 1, "tasks": [
                    {"name": n, "instances": INSTANCES, "perturbed": False} for n in TASKS]})
            elif op == "reset":
                if req["task"] not in TASKS or not 0 <= req["instance"] < INSTANCES:
                    send({"error": f"no instance {req['instance']} of task {req['task']}"})
                    continue
                if episode is not None:
                    episode.env.close()
                episode = Episode(req["task"], req["instance"])
                send(reset_answer(episode))
            elif op == "step":
                if episode is None:
                    send({"error": "step before reset"})
                    continue
                send(episode.step(req["action"]))
            elif op == "close":
                send({})
                break
            else:
                send({"error": f"unknown op {op!r}"})
        except Exception as e:  # a bad request is refused, the bridge keeps serving
            send({"error": f"{type(e).__name__}: {e}"})


def solve(task, instance):
    """Plays the game's own walkthrough."""
    ep = Episode(task, instance)
    for command in list(ep.state["policy_commands"] or []):
        if ep.step(command)["goal_reached"]:
            return True
    return False


if __name__ == "__main__":
    if "--solve" in sys.argv:
        tasks = [a for a in sys.argv[1:] if a in TASKS] or list(TASKS)
        for task in tasks:
            solved = sum(solve(task, i) for i in range(INSTANCES))
            print(f"textworld/{task}: {solved}/{INSTANCES} solved by the walkthrough", flush=True)
    else:
        serve()
