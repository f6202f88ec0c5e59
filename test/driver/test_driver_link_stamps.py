"""How the serial link stamps samples: the time the read returned, less the wire time of
the sample and of every byte after it in that read (10 bits a byte at the baud rate), so
each sample of a burst gets the time the device started sending it."""
from gripper_driver.link import SerialLink
from gripper_driver.protocols import make_protocol
from phri_tools.emulators import v8_line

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


def test_stamps_strictly_increase_even_when_the_clock_says_otherwise():
    link, samples = link_and_samples()
    line = v8_line([1.0] * 12)
    link._received(line, 5_000_000_000)
    link._received(line, 4_000_000_000)              # a clock step back
    link._received(line + line, 5_000_000_000 - 1)
    stamps = [s.stamp_ns for s in samples]
    assert stamps[1] == stamps[0] + 1 and stamps[2] == stamps[1] + 1 and stamps[3] == stamps[2] + 1
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
