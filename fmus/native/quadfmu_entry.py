"""resources/quadfmu_entry.py: the module pythonfmu 0.7.0's findClass executes.

resources/slavemodule.txt names this module.  findClass imports it, executes
this file in its namespace and returns the module's attribute named after the
deepest Fmi2Slave subclass the execution defined.  This file defines none, so
findClass returns the attribute "", which quadfmu_boot.enter set to the
adapter class imported under the extraction folder's own prefix.
"""
