"""FMI co-simulation: ``hil fmu-export`` writes our plant as an FMU (docs/fmi.md).

- :mod:`hil.fmi.model`: what an exported FMU carries, taken from a preset, its mismatch and
  a scenario's hull motion (the numbers :class:`plant.Plant` would run on);
- :mod:`hil.fmi.variables`: its variables (names, value references, units), the one table
  the model description and the C header are both written from;
- :mod:`hil.fmi.description`: modelDescription.xml (FMI 2.0 and 3.0);
- :mod:`hil.fmi.export`: the sources, the generated header, the hull table, the linux64
  binary and the zip.

The C is hil/fmi/c/: the FMI 2 and FMI 3 functions (one file each) around the plant of
plant_fmu.h, which includes plant/batch/c/batch_plant.c in its one-lane
build, the C tick that tests/plant holds bit-exact with :meth:`plant.Plant.step`.
"""
