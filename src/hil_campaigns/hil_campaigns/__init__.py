"""hil_campaigns: the roof of hil-fault-lab.

It holds what runs a whole test: the campaign schema (it validates vehicle, task and sensor files,
so it sits above hil_dynamics and hil_sensors), running a campaign offline and over the node graph
(``runner``), the recorder node, bag I/O (``bag``), sweeps (``sweep``), reports and analysis tools,
the launcher and the ``hil`` command line. Nothing below imports it.
"""
