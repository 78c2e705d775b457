"""petrictl: robot task Petri nets learned from demonstration, with error recovery and analysis.

The library is organised as free functions over one data type, :class:`petrictl.net.Net`:
``petrictl.io`` reads and writes nets, ``petrictl.analysis`` explores and judges them,
``petrictl.plan`` finds firing sequences, ``petrictl.learn`` builds nets from demonstrations,
``petrictl.sim`` is the simulated world and ``petrictl.run`` the execution loop.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
