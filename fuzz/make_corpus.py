#!/usr/bin/env python3
"""Writes the seed corpus of fuzz_las_reader: tiny LAS files (2 points each) for every version
and point format, one with GeoKeys, one with a WKT VLR, one with an extra-bytes VLR and one LAS
1.4 file with an EVLR. Independent of lisar's writer (laid out here from the LAS 1.4 R15
tables). Usage: fuzz/make_corpus.py [OUT_DIR] (default fuzz/corpus/las)."""
import os
import struct
import sys

RECORD = [20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67]
HEADER = {0: 227, 1: 227, 2: 227, 3: 235, 4: 375}


def vlr(user, rid, payload):
    return struct.pack('<H16sHH32s', 0, user.encode(), rid, len(payload), b'') + payload


def las(minor, pf, vlrs=b'', nvlr=0, extra=0, evlr=b''):
    hs = HEADER[minor]
    rl = RECORD[pf] + extra
    n = 2
    points = b''
    for i in range(n):
        rec = bytearray(rl)
        struct.pack_into('<iiiH', rec, 0, 1000 * i, -2000 * i, 300 + i, 500 + i)
        if pf < 6:
            rec[14] = (1 + i) | (2 << 3)
            rec[15] = 2 + 4 * i
        else:
            rec[14] = (1 + i) | (2 << 4)
            rec[16] = 2 + 4 * i
        if pf >= 6 or pf in (1, 3, 4, 5):
            struct.pack_into('<d', rec, 22 if pf >= 6 else 20, 1000.5 + i)
        points += bytes(rec)
    offset = hs + len(vlrs)
    h = bytearray(hs)
    h[0:4] = b'LASF'
    struct.pack_into('<H', h, 6, 16 if minor == 4 else 0)
    h[24], h[25] = 1, minor
    h[26:30] = b'fuzz'
    struct.pack_into('<HIIBH', h, 94, hs, offset, nvlr, pf, rl)
    struct.pack_into('<I', h, 107, n if pf < 6 else 0)
    struct.pack_into('<3d', h, 131, 0.01, 0.01, 0.01)  # scale
    struct.pack_into('<3d', h, 155, 0, 0, 0)  # offset
    struct.pack_into('<6d', h, 179, 10, 0, 0, -20, 3.01, 3.0)  # max x, min x, max y, ...
    if minor == 4:
        evlr_start = offset + len(points) if evlr else 0
        struct.pack_into('<QIQ', h, 235, evlr_start, 1 if evlr else 0, n)
        struct.pack_into('<QQ', h, 255, 1, 1)
    return bytes(h) + vlrs + points + evlr


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__),
                                                              'corpus', 'las')
    os.makedirs(out, exist_ok=True)
    files = {}
    for minor, formats in ((0, [0, 1]), (2, [0, 1, 2, 3]), (3, [4, 5]), (4, range(11))):
        for pf in formats:
            files[f'v1{minor}_pf{pf}.las'] = las(minor, pf)
    keys = struct.pack('<16H', 1, 1, 0, 3, 1024, 0, 1, 1, 3072, 0, 1, 32617, 4099, 0, 1, 9001)
    files['geokeys.las'] = las(2, 3, vlr('LASF_Projection', 34735, keys), 1)
    wkt = b'PROJCS["WGS 84 / UTM zone 17N",GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",' \
          b'6378137,298.257223563]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]],' \
          b'PROJECTION["Transverse_Mercator"],PARAMETER["latitude_of_origin",0],PARAMETER[' \
          b'"central_meridian",-81],PARAMETER["scale_factor",0.9996],PARAMETER["false_easting",' \
          b'500000],PARAMETER["false_northing",0],UNIT["metre",1],AUTHORITY["EPSG","32617"]]\0'
    files['wkt.las'] = las(4, 6, vlr('LASF_Projection', 2112, wkt), 1)
    desc = bytearray(192)
    desc[2] = 9  # float32
    desc[4:8] = b'hag\0'
    files['extra_bytes.las'] = las(4, 7, vlr('LASF_Spec', 4, bytes(desc)), 1, extra=4)
    evlr = struct.pack('<H16sHQ32s', 0, b'LASF_Projection', 2112, len(wkt), b'') + wkt
    files['evlr.las'] = las(4, 6, evlr=evlr)
    for name, data in files.items():
        with open(os.path.join(out, name), 'wb') as f:
            f.write(data)
    print(f'{len(files)} seed files in {out}')


if __name__ == '__main__':
    main()
