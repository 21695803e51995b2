"""The Fig. 8 map: the largest certified interval for every feedback gain, the region, the dwell bounds.

* :mod:`.search` — the paper's linear search and a bisection on the same path;
* :mod:`.region` — the map over gains (entry point :func:`~repswitch.robustness.maps.region.gain_map`)
  and the certified region of the ``(delta_min, delta_max)`` plane;
* :mod:`.dwell` — per gain, certified dwell-time interval and destabilising bounds side by side;
* :mod:`.distributed` — the same maps as cached tasks, in this process or on a Dask cluster.
"""
