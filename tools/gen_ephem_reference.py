#!/usr/bin/env python3
"""Generate the external Sun/Moon reference used by adkit's validation tests.

Writes crates/adkit/tests/data/ephem_reference_2000_2050.csv: geocentric unit
vectors to the Sun and the Moon in the frame of the mean equator and mean
equinox of date (MOD), at 200 deterministic UTC epochs spread over 2000-2050.

How the reference is computed (all offline):
  * astropy's built-in ERFA ephemeris (no kernel download):
    ``get_body(name, t, ephemeris='builtin')`` gives the geocentric apparent
    position in GCRS (Earth: ERFA epv00; Moon: ERFA moon98, Meeus's
    simplified ELP, good to a few arcseconds).
  * The GCRS vector is then transformed to
    ``PrecessedGeocentric(equinox=t, obstime=t)``: frame bias + precession to
    the mean equator and mean equinox of date, no nutation. That is the frame
    of Vallado's low-precision Sun (Algorithm 29) and Moon (Algorithm 31).
  * IERS auto-download is switched off; the tables bundled with
    astropy-iers-data are used and any degraded-accuracy warning is accepted
    (polar motion and UT1 do not enter geocentric directions).

Usage:  pip install astropy && python3 tools/gen_ephem_reference.py
The output is deterministic for fixed package versions, recorded in its header.
"""

import pathlib
import sys
import warnings

import astropy
import erfa
import numpy as np
from astropy.utils import iers

iers.conf.auto_download = False
iers.conf.auto_max_age = None

from astropy import units as u  # noqa: E402
from astropy.coordinates import PrecessedGeocentric, get_body  # noqa: E402
from astropy.time import Time  # noqa: E402

N_EPOCHS = 200
START_UTC = "2000-01-01T00:00:00"
END_UTC = "2050-01-01T00:00:00"

OUT = (
    pathlib.Path(__file__).resolve().parent.parent
    / "crates/adkit/tests/data/ephem_reference_2000_2050.csv"
)


def epochs():
    """200 UTC epochs, evenly spaced from 2000-01-01 to 2050-01-01 inclusive
    (step ≈ 91.78 d, so the time of day and the lunar phase both vary), rounded
    to whole seconds so the ISO strings are exact."""
    t0 = Time(START_UTC, scale="utc")
    t1 = Time(END_UTC, scale="utc")
    span_s = (t1 - t0).to_value(u.s)
    offsets = np.round(np.linspace(0.0, span_s, N_EPOCHS))
    return t0 + offsets * u.s


def mod_unit_vectors(body, t):
    gcrs = get_body(body, t, ephemeris="builtin")
    mod = gcrs.transform_to(PrecessedGeocentric(equinox=t, obstime=t))
    xyz = mod.cartesian.xyz.to_value(u.km).T
    return xyz / np.linalg.norm(xyz, axis=1, keepdims=True)


def main():
    with warnings.catch_warnings():
        # UTC after the last known leap second (2017) is "dubious" to ERFA: it
        # assumes no new leap seconds, as hifitime does. IERS degraded-accuracy
        # warnings, if any, are left visible and accepted.
        warnings.simplefilter("ignore", erfa.ErfaWarning)
        t = epochs()
        sun = mod_unit_vectors("sun", t)
        moon = mod_unit_vectors("moon", t)
        iso = t.utc.strftime("%Y-%m-%dT%H:%M:%SZ")

    header = [
        "# Sun and Moon geocentric unit vectors, mean equator and mean equinox of date (MOD).",
        "# Made by tools/gen_ephem_reference.py with astropy "
        f"{astropy.__version__}, pyerfa {erfa.__version__}, numpy {np.__version__}, "
        f"Python {sys.version.split()[0]}.",
        "# astropy get_body(name, t, ephemeris='builtin') in GCRS (ERFA epv00 / moon98, "
        "light-time and aberration as astropy applies them),",
        "# transformed to PrecessedGeocentric(equinox=t, obstime=t) (bias + precession, no nutation).",
        f"# {N_EPOCHS} UTC epochs evenly spaced {START_UTC}Z..{END_UTC}Z, rounded to whole seconds; "
        "IERS auto-download off.",
        "epoch_utc,sun_x,sun_y,sun_z,moon_x,moon_y,moon_z",
    ]
    rows = [
        f"{e},{s[0]:.12f},{s[1]:.12f},{s[2]:.12f},{m[0]:.12f},{m[1]:.12f},{m[2]:.12f}"
        for e, s, m in zip(iso, sun, moon)
    ]
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text("\n".join(header + rows) + "\n")
    print(f"wrote {len(rows)} epochs to {OUT}")


if __name__ == "__main__":
    main()
