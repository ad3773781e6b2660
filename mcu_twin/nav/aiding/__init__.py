"""Aiding sources of the navigation unit, one module per source (ROADMAP): each decides *when*
and *with what* a measurement is fused -- its epoch, its noise, its own counters -- and leaves
the maths to the filter (the navigation-filter interface of ``nav.ekf``)."""
