"""``hil.replay.alloc_probe`` (the board's heap per function, ``benchmarks/bench_m4_alloc.py``) in a
real MicroPython: it counts from the start it is given and tells a function that allocates from
one that does not."""
from hil.replay import alloc_probe

FUNCTIONS = (("mcu_twin.nav.process_noise", "TemperatureSteps", "temperature", 2),
             ("mcu_twin.nav.process_noise", "TemperatureSteps", "take", 1))


def test_the_probe_counts_calls_after_its_start_and_their_heap(micropython):
    before, after = alloc_probe.code(FUNCTIONS, 2)
    run = ("from mcu_twin.nav.process_noise import TemperatureSteps\nts = TemperatureSteps()\n"
           "for k in range(10):\n    ts.temperature(0, 20.0 + k * 0.37)\n    ts.take(0)\n")
    out = micropython.exec(before + run + after)
    res = alloc_probe.results([ln[2:] for ln in out.splitlines() if ln.startswith("P ")], FUNCTIONS)
    calls, nbytes = res["TemperatureSteps.temperature"]
    assert calls == 8 and nbytes > 0            # the 3rd to 10th call; a float difference each
    assert res["TemperatureSteps.take"] == (8, 0)     # a list's item returned, a constant stored


def test_the_jn_s_probed_functions_exist_with_the_arity_given():
    """Each of ``JN_FUNCTIONS`` is there and takes the arguments its wrapper passes (a wrong count
    would stop the board's replay)."""
    import importlib
    import inspect
    for mod, cls, meth, nargs in alloc_probe.JN_FUNCTIONS:
        owner = importlib.import_module(mod)
        f = getattr(owner if cls is None else getattr(owner, cls), meth)
        params = list(inspect.signature(f).parameters.values())[0 if cls is None else 1:]
        required = [p for p in params if p.default is inspect.Parameter.empty]
        assert len(required) <= nargs <= len(params), (mod, cls, meth, nargs, params)
