"""The study's web service: participant and experimenter pages and ``POST /v1/decide``."""

from hrcopt.service.app import create_app

__all__ = ["create_app"]
