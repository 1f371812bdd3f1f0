"""Site terrain and material maps: parsing uploads into site metres, and their summaries.

Terrain uploads (LandXML TIN, ESRI ASCII grid, GeoTIFF DEM, STL/OBJ/PLY/GLB
mesh, CSV/.npy height grid) become a :class:`~worksite_engine.site.terrain_surface.TerrainSurface`
through :func:`~worksite_engine.site.terrain_formats.parse_terrain`; soil maps
(a grid of soil-class codes, or GeoJSON polygons) become a
:class:`~worksite_engine.site.material_map.MaterialMap` through
:func:`~worksite_engine.site.material_formats.parse_material_map`. Both are placed on the
site's coordinate reference system (:class:`~worksite_engine.site.site_crs.SiteCrs`) with
pyproj, from the CRS the file declares or the upload names (:mod:`.site_placement`).
Everything here is pure: bytes in, frozen dataclasses out, and a
:class:`~worksite_engine.site.errors.SiteFileError` with a sentence a site
manager can act on when the upload is unusable.
"""
