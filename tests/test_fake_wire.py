"""The fake MG400's command ports against hostile bytes, over real TCP: whatever arrives is answered
with an error reply (or dropped) and the connection goes on; a command over the limit is answered
and the connection closed, and the server goes on serving. The framing does not depend on how the
bytes are split."""

import socket
import time

import pytest

from mgtui.devices.mg400.fake import COMMAND_ERROR, FakeMG400
from mgtui.devices.mg400.wire import MAX_COMMAND_BYTES, CommandFramer, Frame, Reply, ReplyFramer, parse_reply
from mgtui.devices.sim import SimCell

pytestmark = pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning")  # no thread dies
TIMEOUT_S = 2.0

HOSTILE = {                                   # what is sent → how many error replies it gets
    "a 0xff byte": (b"\xff", 1),
    "0xff bytes then a newline": (b"\xff\xfe\xfd\n", 1),
    "invalid UTF-8 inside a command": (b"GetPose(\xe2\x82)", 1),
    "invalid UTF-8 before a command": (b"\xc3\x28", 1),
    "UTF-8 in a command name": ("RobötMode()".encode(), 2),                  # `Rob\xc3\xb6`, then `tMode()`
    "NUL bytes": (b"\x00\x00\x00", 1),
    "a NUL inside a command name": (b"Robot\x00Mode()", 2),
    "a NUL inside the brackets": (b"RobotMode(\x00)", 1),
    "an unclosed parenthesis": (b"MovJ(1,2,3,4\n", 1),
    "three unclosed parentheses": (b"EnableRobot(((\n", 1),
    "an unclosed parenthesis, CRLF": (b"GetPose(\r\n", 1),
    "a lone closing parenthesis": (b")", 1),
    "lone closing brackets": (b"]})", 1),
    "a brace closed by a parenthesis": (b"SetTool(1,{1,2,3,4)\n", 1),
    "crossed brackets": (b"MovJ(1,{2,3)}", 2),
    "brackets with no name": (b"(1,2)", 1),
    "a bare value block": (b"{1,2}\n", 1),
    "a reply sent back": (b"0,{},Mov(1;2);", 3),                               # `0,{},`, `Mov(1;2)` and `;`
    "semicolons": (b";;;", 1),
    "a word and a newline": (b"hello\n", 1),
    "an empty line": (b"\n", 0),
    "only CRLF": (b"\r\n", 0),
    "blanks and tabs": (b" \t \r\n\t", 0),
}
OVER_LONG = {
    "a megabyte of letters": b"a" * 1_000_000,
    "a megabyte inside brackets": b"MovJ(" + b"1," * 500_000,
    "a megabyte of 0xff": b"\xff" * 1_000_000,
    "a megabyte of blanks": b" " * 1_000_000,
    "a line one byte over": b"GetPose(" + b"0" * (MAX_COMMAND_BYTES - 8) + b")",
}


@pytest.fixture(scope="module")
def fake():
    with FakeMG400(SimCell.create(0, bare=True)) as f:
        yield f


@pytest.fixture
def dashboard(fake):
    with socket.create_connection((fake.host, fake.ports[0]), timeout=TIMEOUT_S) as s:
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        yield s


def read_replies(conn: socket.socket, count: int):
    framer, got = ReplyFramer(), []
    while len(got) < count:
        data = conn.recv(65536)
        assert data, f"closed after {len(got)} of {count} replies"
        got += framer.feed(data)
    assert len(got) == count, got
    return [parse_reply(text) for text in got]


def assert_robot_mode(reply):
    assert (reply.error_id, reply.echo) == (0, "RobotMode()") and reply.values.isdigit(), reply


@pytest.mark.parametrize("hostile, refused", HOSTILE.values(), ids=HOSTILE.keys())
def test_hostile_bytes_get_error_replies_and_the_connection_goes_on(dashboard, hostile, refused):
    dashboard.sendall(hostile)
    dashboard.sendall(b"RobotMode()")
    *errors, last = read_replies(dashboard, refused + 1)
    assert [r.error_id for r in errors] == [COMMAND_ERROR] * refused
    assert_robot_mode(last)                                                     # the replies framed as they should


def test_what_is_refused_is_echoed_escaped_so_the_reply_frames(dashboard):
    dashboard.sendall(b"\xff(;\\)\n")
    assert read_replies(dashboard, 1) == [Reply(COMMAND_ERROR, "", "\\xff\\x28\\x3b\\x5c\\x29")]


def test_frames_do_not_depend_on_how_the_bytes_arrive():
    stream = b"".join(h for h, _ in HOSTILE.values()) + b"RobotMode()SetTool(1,{1,2,3,4})\r\n"
    whole = CommandFramer().feed(stream)
    assert whole[-2:] == [Frame(b"RobotMode()"), Frame(b"SetTool(1,{1,2,3,4})")]
    for cut in range(len(stream)):
        framer = CommandFramer()
        assert framer.feed(stream[:cut]) + framer.feed(stream[cut:]) == whole, cut
    framer = CommandFramer()
    assert [f for k in range(len(stream)) for f in framer.feed(stream[k:k + 1])] == whole


@pytest.mark.parametrize("hostile", OVER_LONG.values(), ids=OVER_LONG.keys())
def test_an_over_long_command_is_refused_and_closes_only_its_connection(fake, dashboard, hostile):
    with socket.create_connection((fake.host, fake.ports[0]), timeout=TIMEOUT_S) as victim:
        start = time.monotonic()
        try:
            victim.sendall(hostile)
        except OSError:                       # the fake hung up before taking it all
            pass
        received = b""
        try:
            while data := victim.recv(65536):
                received += data
        except ConnectionResetError:          # unread bytes make the hang-up a reset, which may beat the reply
            pass
        assert time.monotonic() - start < TIMEOUT_S
        assert received == b"" or (received.startswith(f"{COMMAND_ERROR},{{}},".encode()) and received.endswith(b";"))
    dashboard.sendall(b"RobotMode()")                                          # opened before: still served
    assert_robot_mode(*read_replies(dashboard, 1))
    with socket.create_connection((fake.host, fake.ports[0]), timeout=TIMEOUT_S) as fresh:
        fresh.sendall(b"RobotMode()")
        assert_robot_mode(*read_replies(fresh, 1))


def test_a_command_of_the_longest_length_is_answered(dashboard):
    dashboard.sendall(b"GetPose(" + b"0" * (MAX_COMMAND_BYTES - 9) + b")")
    assert read_replies(dashboard, 1)[0].error_id != COMMAND_ERROR


def test_many_commands_in_one_send_are_answered_in_order(dashboard):
    dashboard.sendall(b"RobotMode()GetPose()\r\n" * 200)
    replies = read_replies(dashboard, 400)
    assert [r.echo for r in replies] == ["RobotMode()", "GetPose()"] * 200
    assert all(r.error_id == 0 for r in replies)


@pytest.mark.parametrize("sent, before", [(b"RobotMode()", []), (b"GetErrorID()\nRobotMode()", [0]),
                                          (b"MovJ(1,{2,3,4},5\nRobotMode()", [COMMAND_ERROR])],
                         ids=["a command", "two commands", "a broken command, then one"])
def test_commands_split_into_one_byte_sends_are_answered_once(dashboard, sent, before):
    for k in range(len(sent)):
        dashboard.sendall(sent[k:k + 1])
    *first, last = read_replies(dashboard, len(before) + 1)
    assert [r.error_id for r in first] == before
    assert_robot_mode(last)


def test_the_client_frames_replies_in_linear_time_and_refuses_an_endless_one():
    from mgtui.devices.mg400.wire import MAX_REPLY_BYTES, ReplyFramer

    f = ReplyFramer()
    replies = f.feed(b"0,{},RobotMode();" * 20000)                 # many replies in one read
    assert len(replies) == 20000 and replies[-1] == "0,{},RobotMode();"
    assert f.feed(b"0,{1,") == [] and f.feed(b"2};x") == ["0,{1,2};"] and f.feed(b"y;") == ["xy;"]
    with pytest.raises(ValueError, match="without its end"):
        for _ in range(MAX_REPLY_BYTES // 4096 + 2):
            f.feed(b"{" + b"9" * 4095)
