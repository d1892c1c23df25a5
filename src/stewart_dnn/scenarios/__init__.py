"""The shipped scenario files (``<name>.toml``) and the data they read (CSV), by name.

Imports nothing: the command line lists the names in its help without loading a scenario.
"""

#: The paper's three experiments (Sec. VII).
PAPER_SCENARIOS = ("circle", "infinity", "square")
#: Every scenario shipped here: the paper's, a motion seat's 6-DOF profile from a CSV file
#: (``motion_seat``), a 5-DOF pointing task (``pointing``) and the hobby-size rotary (6-RSS)
#: rig (``rotary``, ``rotary_seat``; docs/rotary.md) and motion cueing (``cue_car``:
#: docs/cueing.md).
SHIPPED_SCENARIOS = (*PAPER_SCENARIOS, "motion_seat", "pointing", "rotary", "rotary_seat",
                     "cue_car")
