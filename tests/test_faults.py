"""stewart_dnn.faults: a scheduled leg fault describes and checks itself (what a run does with
one is tested in tests/test_safety.py; the [[faults]] tables of a scenario in
tests/test_robustness.py)."""

import dataclasses

import pytest

from stewart_dnn.faults import FAULT_KEYS, FAULT_KINDS, Fault, fault_schedule


def test_fault_validates_itself():
    assert Fault(5, 0, "slow", 1).eta == 1.0
    for kw, field in [(dict(leg=6), "leg"), (dict(at=-1.0), "at"), (dict(kind="x"), "kind"),
                      (dict(eta=0.1), "eta")]:
        args = dict(leg=0, at=0.0, kind="locked", **{})
        args.update(kw)
        with pytest.raises(ValueError, match=f"^{field}:"):
            Fault(**args)


def test_numbers_become_floats_and_the_fault_is_frozen():
    f = Fault(3, 1, "slow", 2)
    assert (f.at, f.eta) == (1.0, 2.0)
    assert type(f.at) is float and type(f.eta) is float
    assert Fault(0, 0.5, "locked").eta is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.leg = 1  # type: ignore[misc]
    assert Fault(3, 1, "slow", 2) == f and hash(Fault(3, 1, "slow", 2)) == hash(f)


@pytest.mark.parametrize("args, match", [
    ((True, 0.0, "locked"), r"^leg: expected an integer 0\.\.5, got True"),
    ((1.0, 0.0, "locked"), r"^leg: expected an integer"),
    ((-1, 0.0, "locked"), r"^leg: expected an integer"),
    ((0, "soon", "locked"), r"^at: expected a number, got str 'soon'"),
    ((0, True, "locked"), r"^at: expected a number, got bool"),
    ((0, float("nan"), "locked"), r"^at: expected a finite number"),
    ((0, 10**400, "locked"), r"^at: expected a finite number, got an integer too large"),
    ((0, 0.0, 1), r"^kind: expected one of locked, slow, got 1"),
    ((0, 0.0, "slow"), r"^eta: required for a slow leg"),
    ((0, 0.0, "slow", 0.0), r"^eta: expected a positive speed bound"),
    ((0, 0.0, "slow", -0.1), r"^eta: expected a positive speed bound"),
    ((0, 0.0, "slow", float("inf")), r"^eta: expected a finite number"),
    ((0, 0.0, "slow", "fast"), r"^eta: expected a number"),
    ((0, 0.0, "locked", 0.1), r"^eta: not allowed for a locked leg"),
])
def test_a_bad_field_is_named(args, match):
    with pytest.raises(ValueError, match=match):
        Fault(*args)


def test_from_dict():
    assert Fault.from_dict({"leg": 2, "at": 0.5, "kind": "locked"}) == Fault(2, 0.5, "locked")
    assert Fault.from_dict({"leg": 4, "at": 1, "kind": "slow", "eta": 0.05}) == \
        Fault(4, 1.0, "slow", 0.05)
    with pytest.raises(ValueError, match=r"^colour: unknown key \(allowed: leg, at, kind, eta\)"):
        Fault.from_dict({"leg": 2, "at": 0.5, "kind": "locked", "colour": "red"})
    for missing in ("leg", "at", "kind"):
        data = {"leg": 2, "at": 0.5, "kind": "locked"}
        del data[missing]
        with pytest.raises(ValueError, match=f"^{missing}: missing"):
            Fault.from_dict(data)
    with pytest.raises(ValueError, match="^expected a table with leg, at, kind, eta, got list"):
        Fault.from_dict([2, 0.5, "locked"])


def test_the_declared_kinds_and_keys_are_the_ones_accepted():
    assert FAULT_KINDS == ("locked", "slow")
    assert set(FAULT_KEYS) == {f.name for f in dataclasses.fields(Fault)}
    for kind in FAULT_KINDS:
        assert Fault(0, 0.0, kind, None if kind == "locked" else 0.1).kind == kind


def test_the_schedule_puts_each_fault_on_its_first_tick_at_or_after_its_time():
    faults = [Fault(2, 0.5, "locked"), Fault(4, 0.0012, "slow", 0.05), Fault(1, 0.0010000000001,
                                                                          "slow", 0.1)]
    # 0.5 s at 1 kHz is tick 500; 1.2 ms is tick 2 (the first at or after it); a time a
    # round-off past a tick still counts as that tick
    assert fault_schedule(faults, 1000.0) == [(500, 2, 0.0), (2, 4, 0.05), (1, 1, 0.1)]
    assert fault_schedule((), 1000.0) == []
