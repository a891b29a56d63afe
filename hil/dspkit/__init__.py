"""The DSP kit: the DSP's side of the wire in portable C99, generated from the DBC where it
can be (pack/unpack, E2E Profile 2, message table, presets) and hand-written once where it
cannot (the node, the controllers), plus what runs it in the loop on this machine: a
Linux program on SocketCAN (``stabilizer-dsp``) and a cffi binding for in-process buses.

Modules: ``cgen`` (C literals), ``proto_c`` / ``laws_c`` / ``presets_c`` (the generators;
``laws_c``: the table of C laws from the registry's ``c_port`` rows), ``kit`` (the files),
``build`` (the compiler, float and double builds), ``native`` (cffi, from the header),
``side`` (CDspSide, the C DSP with DspSide's interface), ``controller`` (the C law as a hil
controller, for hil sim), ``process`` (the stabilizer-dsp command line). The C is in
``c/``; docs/dsp-kit.md says how it goes into firmware.
"""
