// SPDX-License-Identifier: BSD-3-Clause
// pointkit turntable firmware for an Arduino (Uno, Nano, Leonardo, ...) driving a stepper through a
// STEP/DIR/ENABLE driver (A4988, DRV8825, TMC2208 in legacy mode). The protocol is documented in
// docs/turntable.md; pointkit::TurntableEmulator (src/scanner/turntable_emulator.cpp) is the
// reference this sketch mirrors, and the host side is pointkit::SerialTurntable.
//
//   G04 T<steps> F<steps/s>  turn by a signed number of steps at a feed rate, reply `ok` when done
//   M17 / M18                motors on / off
//   M114                     `T:<steps since reset>` then `ok`
//   M200                     `version: pointkit-turntable 1.0 steps=<steps per table revolution>` then `ok`
// Anything else: `error: <reason>`. After reset the board prints `ready`.

// Wiring: change to match your board.
const int kStepPin = 3;
const int kDirPin = 2;
const int kEnablePin = 4;           // active low on A4988/DRV8825
const long kStepsPerRevolution = 3200;  // 200-step motor, 16 microsteps, direct drive
const long kMaxFeed = 4000;         // steps/s the driver and motor manage
const long kBaud = 115200;

long position = 0;
bool motorsOn = false;
char line[64];
int lineLength = 0;

void setMotors(bool on) {
  motorsOn = on;
  digitalWrite(kEnablePin, on ? LOW : HIGH);
}

// Blocking move with a constant step rate; a 4 rpm table needs no acceleration ramp.
void moveSteps(long steps, long feed) {
  digitalWrite(kDirPin, steps >= 0 ? HIGH : LOW);
  const unsigned long period = 1000000UL / (unsigned long)feed;
  const long count = steps >= 0 ? steps : -steps;
  unsigned long next = micros();
  for (long i = 0; i < count; ++i) {
    while ((long)(micros() - next) < 0) {
    }
    digitalWrite(kStepPin, HIGH);
    delayMicroseconds(3);
    digitalWrite(kStepPin, LOW);
    next += period;
    position += steps >= 0 ? 1 : -1;
  }
}

// The number after " <letter>" in the line; false when absent or malformed.
bool wordValue(const char* text, char letter, long* value, bool* fractional) {
  for (const char* p = text; *p; ++p) {
    if (*p == letter && (p == text || p[-1] == ' ')) {
      char* end = 0;
      *value = strtol(p + 1, &end, 10);
      *fractional = (*end == '.');
      return end != p + 1 && (*end == ' ' || *end == '\0' || *end == '.');
    }
  }
  return false;
}

void handle(const char* text) {
  while (*text == ' ') ++text;
  if (*text == '\0') return;
  if (strncmp(text, "M200", 4) == 0) {
    Serial.print(F("version: pointkit-turntable 1.0 steps="));
    Serial.println(kStepsPerRevolution);
    Serial.println(F("ok"));
  } else if (strncmp(text, "M17", 3) == 0) {
    setMotors(true);
    Serial.println(F("ok"));
  } else if (strncmp(text, "M18", 3) == 0) {
    setMotors(false);
    Serial.println(F("ok"));
  } else if (strncmp(text, "M114", 4) == 0) {
    Serial.print(F("T:"));
    Serial.println(position);
    Serial.println(F("ok"));
  } else if (strncmp(text, "G04", 3) == 0) {
    long steps = 0, feed = 0;
    bool fracSteps = false, fracFeed = false;
    if (!wordValue(text, 'T', &steps, &fracSteps) || fracSteps) {
      Serial.println(F("error: G04 needs T<integer steps>"));
    } else if (!wordValue(text, 'F', &feed, &fracFeed) || feed <= 0) {
      Serial.println(F("error: G04 needs F<steps per second> > 0"));
    } else if (!motorsOn) {
      Serial.println(F("error: motors off (send M17)"));
    } else {
      moveSteps(steps, feed > kMaxFeed ? kMaxFeed : feed);
      Serial.println(F("ok"));
    }
  } else {
    Serial.print(F("error: unknown command "));
    Serial.println(text);
  }
}

void setup() {
  pinMode(kStepPin, OUTPUT);
  pinMode(kDirPin, OUTPUT);
  pinMode(kEnablePin, OUTPUT);
  setMotors(false);
  Serial.begin(kBaud);
  Serial.println(F("ready"));
}

void loop() {
  while (Serial.available() > 0) {
    const char c = (char)Serial.read();
    if (c == '\n') {
      line[lineLength] = '\0';
      if (lineLength > 0 && line[lineLength - 1] == '\r') line[lineLength - 1] = '\0';
      handle(line);
      lineLength = 0;
    } else if (lineLength < (int)sizeof(line) - 1) {
      line[lineLength++] = c;
    }
  }
}
