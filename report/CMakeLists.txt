# report: colour scales, PNG quicklooks of the map rasters, the self-contained report.html.
lisar_module(report DEPS lisar::core lisar::roughness lisar_dep::json PRIVATE_DEPS lisar_dep::png)
