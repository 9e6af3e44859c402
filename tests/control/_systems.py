"""The general two-input inference systems the fuzzy-file tests build: sets of one MATLAB type on
[0, 10], nine AND rules over them, one output, as a Mamdani or a Sugeno system."""

from __future__ import annotations

import itertools

from armtune.control.inference import InferenceSystem, MembershipFunction, Rule, Variable

#: Sets of every type on [0, 10]: (MATLAB type, parameters), three per input.
SETS = {
    "trimf": [(-5.0, 0.0, 5.0), (0.0, 5.0, 10.0), (5.0, 10.0, 15.0)],
    "trapmf": [(-4.0, -1.0, 2.0, 5.0), (1.0, 4.0, 6.0, 9.0), (5.0, 8.0, 11.0, 14.0)],
    "gaussmf": [(2.0, 0.0), (1.5, 5.0), (2.5, 10.0)],
    "gauss2mf": [(1.0, -1.0, 2.0, 1.0), (1.5, 4.0, 1.0, 6.0), (2.0, 9.0, 1.0, 11.0)],
    "gbellmf": [(2.0, 3.0, 0.0), (1.5, 2.0, 5.0), (2.5, 1.5, 10.0)],
    "sigmf": [(-2.0, 2.5), (0.5, 5.0), (1.5, 7.5)],
}
OUT_RANGE = (0.0, 10.0)
OUT_SETS = [("gaussmf", (1.5, 2.0)), ("trimf", (3.0, 5.0, 7.0)), ("trapmf", (6.0, 7.5, 9.0, 10.0))]
#: The methods of a Sugeno system unless given.
SUGENO_METHODS = {
    "and_method": "prod",
    "or_method": "probor",
    "imp_method": "prod",
    "agg_method": "sum",
    "defuzz_method": "wtaver",
}


def general_system(
    kind: str, system_type: str, *, sampling: str = "ends", or_rule: bool = False, **methods: str
) -> InferenceSystem:
    """A two-input system with sets of type ``kind``, nine AND rules (and, with ``or_rule``, one
    weighted OR rule with a negated input) and one output; ``methods`` replace the defaults."""
    inputs = tuple(
        Variable(
            nm, (0.0, 10.0), tuple(MembershipFunction(f"A{j}", kind, p) for j, p in enumerate(SETS[kind]))
        )
        for nm in ("x1", "x2")
    )
    if system_type == "sugeno":
        out_mfs = (
            MembershipFunction("low", "constant", (1.0,)),
            MembershipFunction("mid", "linear", (0.5, -0.25, 2.0)),
            MembershipFunction("high", "constant", (8.5,)),
        )
        methods = SUGENO_METHODS | methods
    else:
        out_mfs = tuple(MembershipFunction(f"B{j}", k, p) for j, (k, p) in enumerate(OUT_SETS))
    rules = tuple(Rule((i + 1, j + 1), ((i + j) % 3 + 1,)) for i, j in itertools.product(range(3), range(3)))
    if or_rule:
        rules += (Rule((1, -3), (2,), 0.5, 2),)
    return InferenceSystem(
        name=f"{kind}_{system_type}",
        type=system_type,
        inputs=inputs,
        outputs=(Variable("y", OUT_RANGE, out_mfs),),
        rules=rules,
        sampling=sampling,
        **methods,
    )
