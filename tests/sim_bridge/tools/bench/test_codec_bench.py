"""The codec benchmark runs against today's dialect (it prints figures; nothing about speed is asserted)."""
import math

from sim_bridge.tools.bench.codec import run


def test_codec_benchmark_round_trips_every_message_and_reports_each_figure():
    figures = run(40)
    assert set(figures) == {"encode_sensor", "decode_sensor", "encode_command", "decode_command",
                            "pymavlink_pack_signed_sensor", "pymavlink_parse_verify_sensor"}
    assert all(math.isfinite(us) and us > 0 for us in figures.values()), figures
