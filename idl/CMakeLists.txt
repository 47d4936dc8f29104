# DDS types (filled in by the DDS testbed).
