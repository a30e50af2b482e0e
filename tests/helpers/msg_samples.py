"""Shared helpers of the integration tests: nlg_msgs samples with distinct field values, and a
rosbags type store that knows the nlg_msgs types from the .msg files in msg_defs/."""
import pathlib

MSG_DIR = pathlib.Path(__file__).resolve().parents[2] / 'msg_defs' / 'msg'
MSG_NAMES = sorted(p.stem for p in MSG_DIR.glob('*.msg'))


def fill(msg, seed: int = 1, frame_id: str = 'nlg'):
    """Give every field of an nlg_msgs message a distinct, exactly representable value."""
    msg.header.stamp.sec = 1000 + seed
    msg.header.stamp.nanosec = 250_000_000 + seed
    msg.header.frame_id = frame_id
    for i, (name, kind) in enumerate(msg.get_fields_and_field_types().items()):
        if name == 'header':
            continue
        if kind == 'double':
            setattr(msg, name, (seed * 100 + i) * 0.125 - 3.0)  # binary fractions: exact
        elif kind == 'boolean':
            setattr(msg, name, (seed + i) % 2 == 0)
        elif kind == 'uint64':
            setattr(msg, name, 2**40 + seed * 1000 + i)
        else:
            raise AssertionError(f'fill(): add a value rule for {kind} ({type(msg).__name__}.{name})')
    return msg


def nlg_typestore():
    """rosbags type store for ROS 2 Jazzy plus the nlg_msgs types, read from msg_defs/msg/*.msg."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in MSG_NAMES:
        types.update(get_types_from_msg((MSG_DIR / f'{name}.msg').read_text(), f'nlg_msgs/msg/{name}'))
    store.register(types)
    return store


def as_dict(msg) -> dict:
    """Field values of an rclpy message (header flattened) for comparisons."""
    out = {'stamp': (msg.header.stamp.sec, msg.header.stamp.nanosec), 'frame_id': msg.header.frame_id}
    for name in msg.get_fields_and_field_types():
        if name != 'header':
            out[name] = getattr(msg, name)
    return out
