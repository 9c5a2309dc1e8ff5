"""Reference running data, Fourier fits, angle conventions and subject scaling (docs/data.md).

Modules: `gaitdata` (shipped and user cycles), `conventions` (anatomical ↔ model angles), `fourier`
(fits and FMU parameter export), `reference` (speed interpolation, hip reference), `anthropometry`
(de Leva subject parameters), `plots`, `cli`.
"""
