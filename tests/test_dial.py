"""Dial gauges: serial formats over pyserial's loop://, a request-answering fake gauge, typed entry."""

import pytest
import serial

from mgtui.devices.dial import ManualDial, SerialDial, parse_line
from mgtui.errors import DeviceError


def test_the_three_reply_formats_parse():
    assert parse_line("mitutoyo", "01A+0000.123") == pytest.approx(0.123)
    assert parse_line("mitutoyo", "01A-00.12345") == pytest.approx(-0.12345)
    assert parse_line("id-h", "GN01,+0016.2345") == pytest.approx(16.2345)
    assert parse_line("sylvac", "+12.345") == pytest.approx(12.345)
    with pytest.raises(DeviceError, match="unreadable reply 'ERR'"):
        parse_line("sylvac", "ERR")


class FakePushingGauge:
    """A gauge that sends a line when its DATA button is pressed (Mitutoyo): each read finds
    whatever was pressed while it waited (`presses`, one entry per read); `stale` sits in the
    buffer before the first."""

    def __init__(self, presses, stale=b""):
        self.presses, self.buffer = list(presses), stale

    def reset_input_buffer(self):
        self.buffer = b""

    def write(self, data):
        pass

    def read_until(self, terminator):
        data, self.buffer = self.buffer + (self.presses.pop(0) if self.presses else b""), b""
        end = data.find(terminator)
        if end < 0:
            return data
        self.buffer = data[end + 1:]
        return data[:end + 1]

    def close(self):
        pass


def test_a_pushing_gauge_garbage_and_range_errors_lose_nothing_after():
    port = FakePushingGauge([b"01A+0002.350\r", b"\x00\xffgarbage\r01A+0009.000\r", b"01A+0003.000\r",
                             b"01A+0013.000\r", b"", b"01A+0001", b"01A+0001.500\r"])
    dial = SerialDial(port, "mitutoyo", range_mm=(0.0, 12.7), timeout_s=0.2)
    assert dial.read_mm() == pytest.approx(2.35)
    with pytest.raises(DeviceError, match="unreadable reply"):
        dial.read_mm()
    assert dial.read_mm() == pytest.approx(3.0)                   # the burst's tail is not the next reading
    with pytest.raises(DeviceError, match="outside the gauge's range 0…12.7"):
        dial.read_mm()
    with pytest.raises(DeviceError, match="no reading within 0.2 s") as err:
        dial.read_mm()
    assert "DATA button" in err.value.todo
    with pytest.raises(DeviceError, match="partial reply '01A\\+0001'"):
        dial.read_mm()
    assert dial.read_mm() == pytest.approx(1.5)
    dial.close()


def test_a_bounced_press_before_the_reading_is_not_taken_for_it():
    port = FakePushingGauge([b"01A+0004.200\r"], stale=b"01A+0002.350\r01A+0002.351\r")
    assert SerialDial(port, "mitutoyo").read_mm() == pytest.approx(4.2)


class FakeSylvac:
    """Answers `?\\r` with its value after a request, like a Sylvac indicator."""

    def __init__(self, values):
        self.values = list(values)
        self.pending = b""
        self.requests = []

    def reset_input_buffer(self):
        self.pending = b""

    def write(self, data):
        self.requests.append(data)
        if data == b"?\r" and self.values:
            self.pending = self.values.pop(0)

    def read_until(self, terminator):
        out, self.pending = self.pending, b""
        return out

    def close(self):
        pass


def test_a_requesting_gauge_is_asked_before_every_reading():
    gauge = FakeSylvac([b"+2.500\r", b"+2.51", b"+2.520\r"])
    dial = SerialDial(gauge, "sylvac", timeout_s=0.1)
    assert dial.read_mm() == pytest.approx(2.5)
    with pytest.raises(DeviceError, match="partial"):
        dial.read_mm()
    assert dial.read_mm() == pytest.approx(2.52)
    assert gauge.requests == [b"?\r"] * 3


def test_an_absent_port_names_itself():
    with pytest.raises(DeviceError, match="dial gauge on /dev/nope: cannot open"):
        SerialDial("/dev/nope")
    with pytest.raises(DeviceError, match="unknown format"):
        SerialDial("loop://", "inch-o-matic")
    assert serial.VERSION


def test_typed_readings_are_checked_and_asked_again():
    answers = iter(["abc", "13", "2.355", "2,35"])
    prompts = []
    dial = ManualDial(lambda p: prompts.append(p) or next(answers), range_mm=(0.0, 12.7), resolution_mm=0.01)
    assert dial.read_mm() == pytest.approx(2.35)
    assert "not a number" in prompts[1] and "outside the gauge's range" in prompts[2] and "resolution" in prompts[3]
    with pytest.raises(DeviceError, match="no reading entered"):
        ManualDial(lambda p: "").read_mm()
