"""Reports: figures (:mod:`aerosid.report.figures`, the only module importing matplotlib).

Sub-modules are imported on use, so ``import aerosid.report`` stays cheap.
"""
