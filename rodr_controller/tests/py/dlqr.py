"""Independent LQ solution: python-control's dlqr for the A, B, Q, R given as JSON on stdin.
Prints {"k": [[...], [...]], "s": [[...]...], "e": [[re, im], ...]} on stdout."""
import json
import sys

import numpy as np
import control

m = json.load(sys.stdin)
a, b = np.array(m["a"]), np.array(m["b"])
q, r = np.array(m["q"]), np.array(m["r"])
k, s, e = control.dlqr(a, b, q, r)
print(json.dumps({"k": np.asarray(k).tolist(), "s": np.asarray(s).tolist(),
                  "e": [[float(np.real(x)), float(np.imag(x))] for x in e]}))
