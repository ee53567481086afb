#!/usr/bin/env python3
"""A game program for the tests of the process kind: MODE STATE_DIR.

Answers every request with goals that depend only on its seed. In a MODE other than "ok" it
misbehaves once per job: on the first request of game 1 whose id it has not seen (a file in
STATE_DIR remembers the ids across restarts), it does what MODE says. Every start appends its
pid to STATE_DIR/pids.
"""
import json
import os
import sys
import time

mode, state = sys.argv[1], sys.argv[2]
with open(os.path.join(state, "pids"), "a") as f:
    f.write("%d\n" % os.getpid())


def first_time(request):
    if request["game"] != 1:
        return False
    mark = os.path.join(state, "seen-" + request["id"])
    if os.path.exists(mark):
        return False
    open(mark, "w").close()
    return True


def answer(obj):
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


for line in sys.stdin:
    request = json.loads(line)
    seed = request["seed"]
    good = {"id": request["id"], "goals_for": seed % 3, "goals_against": (seed // 3) % 3}
    if mode == "ok" or not first_time(request):
        answer(good)
        continue
    sys.stderr.write("fake_game: misbehaving (%s) on request %s\n" % (mode, request["id"]))
    sys.stderr.flush()
    if mode == "exit":
        sys.exit(3)
    elif mode == "hang":
        time.sleep(3600)
    elif mode == "not_json":
        sys.stdout.write("goals: 2 - 1\n")
        sys.stdout.flush()
    elif mode == "wrong_id":
        answer(dict(good, id=request["id"] + "x"))
    elif mode == "negative":
        answer(dict(good, goals_for=-1))
    elif mode == "fraction":
        answer(dict(good, goals_against=1.5))
    elif mode == "error":
        answer({"id": request["id"], "error": "the fake cannot play this game"})
    else:
        sys.exit("unknown mode " + mode)
