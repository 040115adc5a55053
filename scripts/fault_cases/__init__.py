"""The cases of scripts/faults.py (the command line, the table) and what they are made of.

lab (Case, Outcome, the Lab the cases share, a case's process), checks (the promises
every case is held to and the factories of a case's own), setups (what a case's folder
holds first), drivers (signals, kills, two processes at once), designer (a real GUI
server and its drivers and checks); the cases by kind: files (1), gui (1 and 7),
results (2), refusals (3), signals (3 and 4), outputs (5), messages (6).
"""
