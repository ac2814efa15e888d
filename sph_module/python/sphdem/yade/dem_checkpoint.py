"""YADE's half of a coupled checkpoint (import inside YADE's Python): O.save of the scene at a DEM step,
and O.load of it on restart. Pairs with the liquid's checkpoint of the same step (sphdem/coupling/checkpoint.py).

The FoamCoupling engine is left out of the save: its body list and MPI state are not attributes YADE
serialises, so a loaded copy would not exchange. attach.couple() makes a fresh one after the load; it
exchanges at the loaded iteration (its interval starts at 1), which is the step the liquid resumes with.
What the script needs again after a load (the coupled ids, running statistics) travels in O.tags.

Binary saves (.yade) keep every double exactly, but a loaded scene is not the scene that was saved: the
collider sorts afresh and interactions come back in another order, so contact forces are summed in
another order. In the mixer that round-off (1e-16 m/s after 10 steps) grows to 1e-5 m in 1,000 steps.
So the run that writes a checkpoint continues from its own save, as a restarted run does (the liquid
side rebuilds its lists for the same reason, sphdem/liquid/checkpoint.py): both then go on bit for bit.
"""
import json
import os

from sphdem.coupling import checkpoint as coupled_checkpoint

EXTENSION = ".yade"  # YADE's binary format; .xml would round doubles to text


def save(out, dem_iter, script_state):
    """O.save at DEM iteration `dem_iter`, written under a temporary name and renamed, then the older
    saves pruned, and the scene reloaded from the save. `script_state`: JSON-able dict the script gets
    back from load(). Afterwards the script must couple again (attach.couple) and fetch its engines anew."""
    from yade import O
    from yade.wrapper import FoamCoupling
    path = coupled_checkpoint.dem_path(out, dem_iter, EXTENSION)
    tmp = path.with_name(".tmp-" + path.name)  # keeps the extension that selects the format
    engines = list(O.engines)
    O.tags["sphdem_script_state"] = json.dumps(script_state)
    O.engines = [e for e in engines if not isinstance(e, FoamCoupling)]
    try:
        O.save(str(tmp), quiet=True)
    finally:
        O.engines = engines
    os.replace(tmp, path)
    coupled_checkpoint.prune(out, "dem")
    O.load(str(path), quiet=True)


def load(path):
    """O.load of a save made by save(); returns its script_state."""
    from yade import O
    O.load(str(path), quiet=True)
    return json.loads(O.tags["sphdem_script_state"])
