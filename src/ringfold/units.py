"""Unit conversions between the package's SI units and the units people type.

Contract: constants only. The Python API is SI (m, Pa, N m, J); the command line, study
files and ring files use the source study's units (mm for lengths, GPa for ``E``);
CalculiX decks are written in mm, N and MPa. Every conversion goes through these names.
"""

#: One millimetre in metres.
MM = 1e-3
#: One gigapascal in pascals.
GPA = 1e9
#: One pascal in megapascals (CalculiX decks use N and mm, so stresses are in MPa).
MPA_PER_PA = 1e-6
#: One kg/m^3 in t/mm^3 (the mass density unit consistent with N, mm, s).
DENSITY_T_PER_MM3 = 1e-12
