"""A complete bridge: a counter to bring to a target, one JSON object per line each way."""
import json
import sys

TASKS = [{"name": "counter", "instances": 50, "perturbed": False}]


def send(obj):
    print(json.dumps(obj), flush=True)


for line in sys.stdin:
    req = json.loads(line)
    if req["op"] == "hello":
        send({"protocol": 1, "tasks": TASKS})
    elif req["op"] == "reset":
        value, target = 0, 2 + req["instance"] % 5
        send({"domain": "A counter starts at 0. Actions: 'add' (adds 1), 'check'.",
              "goal": f"bring the counter to {target}",
              "observation": "The counter shows 0.", "actions": ["add", "check"]})
    elif req["op"] == "step":
        action = req["action"].strip().lower()
        if action == "add":
            value += 1
        ok = action in ("add", "check")
        obs = f"The counter shows {value}." if ok else f"Invalid action: '{action}'."
        send({"observation": obs, "ok": ok, "goal_reached": value == target,
              "done": value == target})
    elif req["op"] == "close":
        send({})
        break
