"""resources/quadfmu_entry.py: the module pythonfmu 0.7.0's findClass executes.

resources/slavemodule.txt names this module.  In the FMU binary,
quadfmu_boot.enter puts a module under this name into sys.modules whose
namespace holds the adapter class (imported under the extraction folder's own
prefix) as the attribute "".  findClass executes this file in that namespace
and returns the attribute named after the deepest Fmi2Slave subclass the
execution defined: the code below defines nothing there, so findClass returns
the attribute "", the adapter class.

Imported as a plain module instead (a host that loads a pythonfmu FMU's Python
code itself, from resources/ on sys.path, e.g. the orchestrator's python
backend), it imports the adapter script named in quadfmu_script.txt and
re-exports the script's classes, so such a host finds the adapter class here as
in the script.
"""
if "" not in globals():
    import importlib as _importlib
    import os as _os

    with open(_os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "quadfmu_script.txt"),
              encoding="utf-8") as _f:
        _script = _importlib.import_module(_f.read().strip())
    globals().update({_k: _v for _k, _v in vars(_script).items() if isinstance(_v, type)})
