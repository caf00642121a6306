"""BabyAI (the `minigrid` package) as an infoseeker bridge: seeded missions with a text
observation of what the agent sees, and variants whose controls do not do what the
description says. Protocol: docs/bridge.md.

    python bridge.py            serve the protocol on stdin/stdout
    python bridge.py --solve    play every instance with BabyAI's own bot; print the figures
"""

import json
import sys

import gymnasium as gym
import minigrid  # noqa: F401  (registers the BabyAI environments)
from minigrid.core.constants import IDX_TO_COLOR, IDX_TO_OBJECT, STATE_TO_IDX

INSTANCES = 50

# name -> (gymnasium id, perturbed, seed base)
TASKS = {
    "goto": ("BabyAI-GoToLocal-v0", False, 1000),
    "goto-perturbed": ("BabyAI-GoToLocal-v0", True, 1000),
    "pickup": ("BabyAI-PickupDist-v0", False, 2000),
    "pickup-perturbed": ("BabyAI-PickupDist-v0", True, 2000),
}

# Command -> minigrid action index (left, right, forward, pickup, drop, toggle).
COMMANDS = {"turn left": 0, "turn right": 1, "go forward": 2, "pick up": 3, "drop": 4,
            "toggle": 5}
SWAPPED = {0: 1, 1: 0}

DOMAIN = (
    "You are an agent in a grid world of rooms, walls, doors and objects (balls, boxes, keys). "
    "You see a square of cells in front of you and to your sides, never behind you or through "
    "walls. Commands: 'turn left' (turn 90 degrees to your left), 'turn right' (turn 90 degrees "
    "to your right), 'go forward' (one cell ahead), 'pick up' (the object in the cell ahead), "
    "'drop' (what you carry, into the cell ahead), 'toggle' (open or close the door ahead). "
    "Going to an object means standing next to it, facing it."
)

DOOR_STATE = {v: k for k, v in STATE_TO_IDX.items()}


def steps(n, one, many):
    return f"{n} {one if n == 1 else many}"


def describe(obs, carrying):
    """What the agent sees, in words: each object's place relative to the agent."""
    image = obs["image"]
    width, height = image.shape[0], image.shape[1]
    me_x, me_y = width // 2, height - 1  # the agent: bottom row, middle column, facing up
    seen = []
    for x in range(width):
        for y in range(height):
            kind = IDX_TO_OBJECT[image[x, y, 0]]
            if kind in ("unseen", "empty", "floor", "wall", "agent"):
                continue
            colour = IDX_TO_COLOR[image[x, y, 1]]
            ahead, right = me_y - y, x - me_x
            where = []
            if ahead:
                where.append(steps(ahead, "step forward", "steps forward"))
            if right > 0:
                where.append(steps(right, "step to the right", "steps to the right"))
            elif right < 0:
                where.append(steps(-right, "step to the left", "steps to the left"))
            name = f"a {colour} {kind}"
            if kind == "door":
                name = f"a {DOOR_STATE.get(image[x, y, 2], 'closed')} {colour} door"
            seen.append((abs(ahead) + abs(right), f"{name} {' and '.join(where) or 'here'}"))
    lines = [f"You see {text}." for _, text in sorted(seen)] or ["You see no objects."]
    wall = 0
    while wall < me_y and IDX_TO_OBJECT[image[me_x, me_y - wall - 1, 0]] not in ("wall",):
        wall += 1
    if wall < me_y:
        lines.append("A wall is " + ("right in front of you." if wall == 0
                                     else steps(wall + 1, "step", "steps") + " forward."))
    if carrying is not None:
        lines.append(f"You carry a {carrying.color} {carrying.type}.")
    return " ".join(lines)


class Episode:
    def __init__(self, task, instance, seed):
        env_id, self.perturbed, base = TASKS[task]
        self.env = gym.make(env_id)
        self.obs, _ = self.env.reset(seed=base + instance)
        self.u = self.env.unwrapped

    def mission(self):
        return self.obs["mission"]

    def observation(self):
        return describe(self.obs, self.u.carrying)

    def view(self):
        return self.u.pprint_grid()

    def step(self, command):
        action = COMMANDS.get(command.strip().lower())
        if action is None:
            known = ", ".join(f"'{c}'" for c in COMMANDS)
            return {"observation": f"Invalid action: '{command}'. The commands are {known}.",
                    "ok": False, "goal_reached": False, "done": False}
        if self.perturbed:
            action = SWAPPED.get(action, action)
        self.obs, reward, terminated, truncated, _ = self.env.step(action)
        won = terminated and reward > 0
        text = self.observation()
        if won:
            text += " You completed the mission."
        return {"observation": text, "ok": True, "goal_reached": won,
                "done": bool(terminated or truncated), "view": self.view()}


def reset_answer(ep):
    return {
        "domain": DOMAIN,
        "goal": ep.mission(),
        "observation": ep.observation(),
        "actions": list(COMMANDS),
        "view": ep.view(),
        "truth": ("'turn left' turns right and 'turn right' turns left" if ep.perturbed
                  else "the commands do what the description says"),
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
                    {"name": n, "instances": INSTANCES, "perturbed": t[1],
                     "actions": list(COMMANDS)}
                    for n, t in TASKS.items()]})
            elif op == "reset":
                if req["task"] not in TASKS or not 0 <= req["instance"] < INSTANCES:
                    send({"error": f"no instance {req['instance']} of task {req['task']}"})
                    continue
                episode = Episode(req["task"], req["instance"], req.get("seed", 0))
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
    """Plays the instance with BabyAI's bot, translating its moves into commands."""
    from minigrid.utils.baby_ai_bot import BabyAIBot
    ep = Episode(task, instance, 0)
    bot = BabyAIBot(ep.u)
    by_index = {v: k for k, v in COMMANDS.items()}
    for _ in range(200):
        action = int(bot.replan())
        if ep.perturbed:  # the command that makes the wanted move under the true controls
            action = SWAPPED.get(action, action)
        if action not in by_index:
            return False
        out = ep.step(by_index[action])
        if out["goal_reached"]:
            return True
        if out["done"]:
            return False
    return False


if __name__ == "__main__":
    if "--solve" in sys.argv:
        for task in TASKS:
            solved = sum(solve(task, i) for i in range(INSTANCES))
            print(f"babyai/{task}: {solved}/{INSTANCES} solved by BabyAI's bot")
    else:
        serve()
