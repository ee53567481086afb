#!/usr/bin/env python3
"""A game program for dca's process kind: the surrogate's model (common/surrogate.cpp), in Python.

    python3 surrogate_game.py CONFIG.json

reads the landscape from the dca config file CONFIG.json (its "surrogate" section and the
opponents' "surrogate" goal lines, with dca's defaults), then plays one game per request line
of stdin and answers on stdout (docs/evaluation.md, "Games from a program"). It draws the same
numbers as dca's surrogate, bit for bit (SplitMix64, common/random.cpp), so a search through it
makes the same decisions as one with "evaluation": {"kind": "surrogate"} on the same config.
"""
import json
import sys

MASK = (1 << 64) - 1
GOALS_STREAM = 4  # Stream::kGoals of common/random.h

# DefaultRoleWeights() of common/surrogate.cpp, for the paper's elements 2..11.
DEFAULT_ROLE_WEIGHTS = {2: 0.80, 3: 0.75, 4: 0.95, 5: 1.00, 6: 0.45,
                        7: 0.55, 8: 0.40, 9: 0.10, 10: 0.20, 11: 0.15}


def mix64(x):
    x = (x + 0x9E3779B97F4A7C15) & MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & MASK
    return x ^ (x >> 31)


def hash_seed(stream, inputs):
    h = mix64(stream)
    for v in inputs:
        h = mix64(h ^ mix64(v & MASK))
    return h


class Rng:
    """SplitMix64, as dca::Rng."""

    def __init__(self, seed):
        self.state = seed & MASK

    def next_u64(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)

    def next_double(self):
        return float(self.next_u64() >> 11) * (2.0 ** -53)

    def binomial(self, trials, p):
        return sum(1 for _ in range(trials) if self.next_double() < p)


def at(line, strength):
    weakest, strongest = line
    return weakest + (strongest - weakest) * strength


class Landscape:
    def __init__(self, config):
        surrogate = config.get("surrogate", {})
        elements = config.get("design", {}).get("elements", list(range(2, 12)))
        self.player_types = surrogate.get("player_types", 18)
        self.chances = surrogate.get("chances", 16)
        if "role_weights" in surrogate:
            weights = {int(k): float(v) for k, v in surrogate["role_weights"].items()}
        else:
            weights = {e: DEFAULT_ROLE_WEIGHTS[e] for e in elements}
        self.weight = weights
        self.coupling = {}
        z = 0.0
        for element in sorted(weights):  # std::map order
            z += weights[element]
        for i in surrogate.get("interactions", []):
            a, b, w = i["a"], i["b"], float(i["weight"])
            self.coupling[(a, b)] = self.coupling.get((a, b), 0.0) + w
            self.coupling[(b, a)] = self.coupling.get((b, a), 0.0) + w
            z += max(w, 0.0)
        self.normaliser = z if z > 0.0 else 1.0
        self.opponents = {o["name"]: o.get("surrogate", {}) for o in config["opponents"]}

    def strength(self, design, seed):
        types = Rng(seed)
        quality = sorted((types.next_double() for _ in range(self.player_types)), reverse=True)
        s = 0.0
        for r, a in enumerate(design):
            s += self.weight[a] * quality[r]
            for t in range(r + 1, len(design)):
                c = self.coupling.get((a, design[t]))
                if c is not None:
                    s += c * quality[r] * quality[t]
        return s / self.normaliser

    def goals(self, request, expected_for, expected_against):
        noise = Rng(hash_seed(GOALS_STREAM, [request["seed"], request["test"]]))
        chances = float(self.chances)
        goals_for = noise.binomial(self.chances, expected_for / chances)
        goals_against = noise.binomial(self.chances, expected_against / chances)
        return goals_for, goals_against

    def play(self, request):
        if "team" in request:  # a round robin among the opponents: team against opponent
            a, b = self.opponents[request["team"]], self.opponents[request["opponent"]]
            duel = lambda x, y: (at(y["goals_for"], x["strength"]) +
                                 at(x["goals_against"], y["strength"])) / 2.0
            return self.goals(request, duel(a, b), duel(b, a))
        if "strength" in request:  # a batch variant of fixed strength
            q = request["strength"]
        else:
            q = self.strength(request["design"], request["seed"])
        o = self.opponents[request["opponent"]]
        return self.goals(request, at(o["goals_for"], q), at(o["goals_against"], q))


def main():
    with open(sys.argv[1]) as f:
        landscape = Landscape(json.load(f))
    for line in sys.stdin:
        request = json.loads(line)
        try:
            goals_for, goals_against = landscape.play(request)
            answer = {"id": request["id"], "goals_for": goals_for, "goals_against": goals_against}
        except (KeyError, ValueError, TypeError) as e:
            answer = {"id": request["id"], "error": "cannot play: %r" % (e,)}
        sys.stdout.write(json.dumps(answer) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
