"""How the serial link stamps samples: the time the read returned, less the wire time of
the sample and of every byte after it in that read (10 bits a byte at the baud rate), so
each sample of a burst gets the time the device started sending it."""
import logging

from gripper_driver.link import SerialLink
from gripper_driver.protocols import make_protocol
from phri_live.emulators import v8_line

BAUD = 500000
BYTE_NS = 10e9 / BAUD           # 20 µs a byte


def link_and_samples():
    samples = []
    link = SerialLink('/dev/null', BAUD, make_protocol('taislab_v8', 4), samples.append)
    link._received(b'\r\n', 1_000_000_000)      # past the start-up line, as after an open
    return link, samples


def test_each_sample_of_a_burst_is_stamped_when_the_device_began_sending_it():
    link, samples = link_and_samples()
    lines = [v8_line([float(k)] * 12) for k in range(1, 4)]
    burst = b''.join(lines)
    read_ns = 2_000_000_000
    link._received(burst, read_ns)
    starts = [sum(len(line) for line in lines[:k]) for k in range(3)]
    assert [s.stamp_ns for s in samples] == [int(read_ns - (len(burst) - start) * BYTE_NS) for start in starts]
    assert samples[0].stamp_ns == read_ns - len(burst) * 20_000
    assert link.samples == 3 and link.bytes_received == 2 + len(burst)


def test_a_clock_step_back_publishes_nothing_and_a_burst_too_fast_is_stamped_in_between(caplog):
    link, samples = link_and_samples()
    line = v8_line([1.0] * 12)
    link._received(line, 5_000_000_000)
    first = samples[0].stamp_ns
    with caplog.at_level(logging.INFO, logger='gripper_driver.link'):
        link._received(line, 4_000_000_000)             # the clock stepped back: no stamp to give
    assert len(samples) == 1 and link.parser.dropped['clock_went_back'] == 1 and link.samples == 1
    assert [r.getMessage() for r in caplog.records] == [
        '/dev/null: dropping input (clock_went_back): the clock reads no later than the last sample: '
        'it stepped back; sample not published; further ones of this kind are counted in /diagnostics, '
        'not logged']
    # two lines read 1 µs after the last stamp: their wire-time estimates lie before it, so
    # each takes the middle between the stamp before it and the clock reading
    read_ns = first + 1000
    link._received(line + line, read_ns)
    second = (first + read_ns) // 2
    third = (second + read_ns) // 2
    assert [s.stamp_ns for s in samples] == [first, second, third]
    assert link.parser.dropped['clock_went_back'] == 1
