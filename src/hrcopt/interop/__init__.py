"""Bridges to the field's tools: Gambit's ``.efg`` files (:mod:`hrcopt.interop.gambit`) and a
PettingZoo AEC environment of the assembly task (:mod:`hrcopt.interop.pettingzoo_env`)."""
