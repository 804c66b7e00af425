"""The bus every module uses: Zenoh sessions, keys, the msgpack codec, pub/sub, RPC, presence."""
from shared.bus import messages
from shared.bus.codec import DecodeError, Header, message
from shared.bus.keys import InvalidKey, join, validate_chunk, validate_key
from shared.bus.node import Node, Presence, Publisher, Received, RpcClient, Subscriber
from shared.bus.rpc import NoAnswer, RpcError, Vocabulary
from shared.bus.settings import BusSettings, free_endpoint, open_session
from shared.bus.words import WordsError, format_words, parse_words

__all__ = ["messages", "DecodeError", "Header", "message", "InvalidKey", "join", "validate_chunk",
           "validate_key", "Node", "Presence", "Publisher", "Received", "RpcClient", "Subscriber",
           "NoAnswer", "RpcError", "Vocabulary", "BusSettings", "free_endpoint", "open_session", "WordsError", "format_words",
           "parse_words"]
