"""The one exception type for user mistakes: the CLI prints it as one line and exits non-zero."""


class UserError(Exception):
    """Bad input from the user (scenario file, MJCF model, output path, dataset).

    The message is a complete one-line sentence naming the file, the key and the allowed range.
    """
