"""Hostile input, strangers and crashes, measured on the real processes (issue 14):

* :mod:`.flight`: one supervised mission flight watched by a ground station (shared);
* :mod:`.fuzz`: the hypothesis-driven fuzzer over every message both nodes handle;
* :mod:`.kill`: the kill matrix (kill -9 / SIGSTOP of each process at random moments);
* :mod:`.dos`: the denial-of-service bounds (heartbeat and PARAM_SET floods).

``bench/fuzz.py``, ``bench/kill_matrix.py`` and ``bench/dos.py`` run them at full size and
print the figures; the tests run the same code shorter.
"""
