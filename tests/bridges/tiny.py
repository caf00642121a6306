"""A tiny bridge for the tests: a corridor to walk to its door, with a variant whose controls
are swapped, and switches that make it fail in each way a bridge can.

    tiny.py [--fail crash|malformed|hang|version|refuse] [--at N] [--pid-file PATH]
            [--started PATH] [--escapes]

--fail acts at the N-th step request (default 1); `version` answers hello with another
protocol version (with --started: only once the file PATH exists, which the first start
creates, as a bridge upgraded after it was registered). --pid-file writes the process id there
(tests check it is gone). --escapes puts terminal control sequences in the view and the
truth (a window title, colours, a screen clear), which the playground must draw inert.
"""

import json
import os
import sys
import time

args = sys.argv[1:]
fail = args[args.index("--fail") + 1] if "--fail" in args else None
at = int(args[args.index("--at") + 1]) if "--at" in args else 1
if "--pid-file" in args:
    with open(args[args.index("--pid-file") + 1], "w") as f:
        f.write(str(os.getpid()))

EXAMPLE = """Your task is to: reach the door
Initial state:
The door is 1 step ahead.
> look
The door is 1 step ahead.
> forward
You step forward. You reached the door.
"""

TASKS = [
    {"name": "corridor", "instances": 50, "perturbed": False, "examples": EXAMPLE,
     "actions": ["forward", "back", "look"]},
    {"name": "corridor-swapped", "instances": 50, "perturbed": True},
]

DOMAIN = ("You stand in a corridor with a door at its end. Actions: 'forward' (one step "
          "toward the door), 'back' (one step away from it), 'look'.")


def answer(obj):
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


wrong_version = fail == "version"
if wrong_version and "--started" in args:
    marker = args[args.index("--started") + 1]
    wrong_version = os.path.exists(marker)
    open(marker, "a").close()

escapes = "--escapes" in args


def dressed(text):
    """`text`, with control sequences in it under --escapes (removed, it reads the same)."""
    if not escapes:
        return text
    return (text.replace("[you]", "[you]\x1b]2;pwned\x07")
            .replace("[door]", "\x1b[31m[door]\x1b[0m\x1b[2J")
            .replace("hidden", "\x1b[5mhidden"))


state = {}
steps = 0
sys.stderr.write(f"tiny bridge started, pid {os.getpid()}\n")
sys.stderr.flush()
for line in sys.stdin:
    req = json.loads(line)
    op = req["op"]
    if op == "hello":
        answer({"protocol": 99 if wrong_version else 1, "tasks": TASKS})
    elif op == "reset":
        length = 2 + req["instance"] % 3
        state = {"pos": 0, "len": length, "swapped": req["task"] == "corridor-swapped"}
        answer({
            "domain": DOMAIN,
            "goal": "reach the door",
            "observation": f"The door is {length} steps ahead.",
            "actions": ["forward", "back", "look"],
            "view": dressed("[you]" + " ." * length + " [door]"),
            "truth": dressed("forward and back are swapped" if state["swapped"]
                             else "nothing hidden"),
        })
    elif op == "step":
        steps += 1
        if fail and steps >= at:
            sys.stderr.write(f"tiny bridge: failing on purpose ({fail}) at step {steps}\n")
            sys.stderr.flush()
            if fail == "crash":
                sys.exit(3)
            if fail == "malformed":
                sys.stdout.write("this is not json\n")
                sys.stdout.flush()
                continue
            if fail == "hang":
                time.sleep(3600)
            if fail == "refuse":
                answer({"error": "I refuse"})
                continue
        action = req["action"].strip().lower()
        delta = {"forward": 1, "back": -1}.get(action)
        if action == "look":
            obs, ok = f"The door is {state['len'] - state['pos']} steps ahead.", True
        elif delta is None:
            obs, ok = f"Invalid action: '{req['action']}'. Try forward, back or look.", False
        else:
            if state["swapped"]:
                delta = -delta
            state["pos"] = max(0, state["pos"] + delta)
            obs, ok = "You step " + ("forward." if delta > 0 else "back."), True
        reached = state["pos"] >= state["len"]
        if reached:
            obs += " You reached the door."
        ahead = state["len"] - state["pos"]
        answer({"observation": obs, "ok": ok, "goal_reached": reached, "done": reached,
                "view": dressed(" ." * state["pos"] + " [you]" + " ." * ahead + " [door]")})
    elif op == "close":
        answer({})
        break
