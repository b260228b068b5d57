"""The float fast path: one query on Python floats, fenced from the vectorised code it mirrors.

A numpy call costs about as much as a few dozen float operations whatever its size, so one query through the
vectorised modules is mostly call overhead.  Each module here is the float twin of the vectorised module of the
same name, with the same function names (:mod:`.ccc` of :mod:`ccc_planner.ccc`, :mod:`.search` of
:mod:`ccc_planner.search`, :mod:`.objectives` of :mod:`ccc_planner.objectives`, :mod:`.dubins` of
:mod:`ccc_planner.dubins`, :mod:`.reachability` of :mod:`ccc_planner.reachability`); both copies take their
constants from :mod:`ccc_planner.families` and :mod:`ccc_planner.tolerances`.  ``test/test_fast_parity.py``
checks every pair on the same random inputs.  The vectorised code imports from here only where it dispatches a
single query on purpose (:func:`ccc_planner.choice.choose_path`, :func:`ccc_planner.reachability.reachable_lengths`,
:func:`ccc_planner.dubins.dubins_candidates`).
"""
