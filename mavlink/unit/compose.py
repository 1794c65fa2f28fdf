"""The composition root: builds a complete unit (sampler, service, protocols) from its parts.

`serve` and the tests both build units here, so a protocol installed in `build_unit` is live
everywhere. Each protocol module exposes `install(service, ...)` and registers its handlers.
"""
from __future__ import annotations

from dataclasses import dataclass

from ahrs.clock import Clock
from mavlink.protocol import connect, ftp, param_protocol, signing, stream_control
from mavlink.protocol.links import Link
from mavlink.unit import live, offsets, sensor_faults, settings
from mavlink.unit.chip_filters import board_gyro_delay_s
from mavlink.unit.calibration import CalSettings, install as install_calibration
from mavlink.unit.sampler import Sampler
from mavlink.unit.service import Service
from params.persistence import Persistence
from params.registry import Registry
from params.store import ParamStore


@dataclass
class UnitOptions:
    """Choices made on the command line (not parameters)."""
    state_dir: str | None = None          # where parameters are persisted; None = in memory only
    calibration: CalSettings | None = None   # calibration windows/time-outs; None = the defaults


def build_unit(board, clock: Clock, links: list[Link], registry: Registry | None = None,
               options: UnitOptions | None = None) -> Service:
    options = options or UnitOptions()
    registry = registry or Registry()
    persistence = None
    if options.state_dir:                 # loaded before anything reads a parameter
        persistence = Persistence(registry, ParamStore(options.state_dir))
        persistence.load(keep=registry.non_defaults())   # values already set (command line) win
    sampler = Sampler(board, settings.build_filter(registry), settings.sensor_models(registry), clock=clock)
    sampler.gyro_delay_s = board_gyro_delay_s(board)
    live.tell_board(sampler, registry)    # full scales (saturation) and the gyro delay (AHRS_QF_LEAD)
    service = Service(sampler, clock, registry, links)
    live.install(service)
    param_protocol.install(service, persistence)
    ftp.install(service)
    connect.install(service)
    stream_control.install(service)
    offsets.install(service)              # SENSOR_OFFSETS on request
    service.calibrator = install_calibration(service, options.calibration)   # .prompt_listeners: the seam
    sensor_faults.install(service)        # read back-off and flaky/saturated/stuck health checks
    # MAVLink 2 signing: the key file lives beside the parameters (no state dir: signing off)
    signing.install(service, signing.Signing(signing.KeyStore(options.state_dir) if options.state_dir else None))
    return service
